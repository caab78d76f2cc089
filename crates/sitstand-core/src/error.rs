//! One error type for the library. Every message says what is wrong and where.

use std::path::Path;

/// What went wrong, by kind: the library returns it from every fallible call and
/// never panics on user input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A model that cannot be built (bad parameter, bad topology, unknown preset).
    #[error("model: {0}")]
    Model(String),
    /// Bad user input, located: `place` is `file:line: field` or as much of it as is known.
    #[error("{place}: {msg}")]
    Input {
        /// Where: `file:line: field`, or as much of it as is known.
        place: String,
        /// What is wrong there.
        msg: String,
    },
    /// A file that could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file, as given.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A configuration where the requested quantity does not exist (singular matrix, no contact).
    #[error("singular: {0}")]
    Singular(String),
    /// A computation that produced a non-finite number.
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// The library's result, with its [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Input`] at `place` (`file:line: field`) saying `msg`.
    pub fn input(place: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Input {
            place: place.into(),
            msg: msg.into(),
        }
    }
    /// An [`Error::Io`] on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
