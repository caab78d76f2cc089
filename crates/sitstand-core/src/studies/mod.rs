//! Studies: what runs methods many times or around one run. A scenario run
//! ([`run`]) is the simplest; co-design searches a device's design with the
//! motion, the fit identifies cost weights from recordings (inverse optimal
//! control), validation predicts measured people, a sweep runs variants of a
//! scenario over a cohort.

pub mod codesign;
pub mod codesign_device_d;
pub mod inverse_dynamics;
pub mod ioc;
pub mod ioc_data;
pub mod ioc_fit;
pub mod ioc_loso;
pub mod ioc_run;
pub mod run;
pub mod sweep;
pub mod validate;
