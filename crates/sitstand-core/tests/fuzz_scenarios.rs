//! Mutation fuzzing of every shipped example and of the sample motions
//! (issue 19): numbers scaled, negated, made NaN, infinite, huge or tiny, keys
//! dropped, types changed, lines deleted or doubled. Every case must keep the
//! properties of `sitstand_core::fuzz`: a located error or a load, no panic,
//! no case past the time budget, a success only with finite numbers.
//!
//! `mutated_examples_keep_the_input_properties` is the bounded proptest run of the
//! normal suite (`SITSTAND_FUZZ_CASES` cases, 600 by default). The recorded run of
//! docs/reliability.md is the ignored test with 10⁴ seeded cases:
//! `SITSTAND_FUZZ_CASES=10000 cargo test --release -p sitstand-core --test fuzz_scenarios -- --ignored --nocapture`.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use sitstand_core::fuzz::{self, Outcome};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

/// Longest a single case may take (load, validation and the cheap solves).
const BUDGET: Duration = Duration::from_secs(10);

/// SplitMix64: a small seeded generator, so that a case is its seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 > 1.0 - p
    }
}

fn read_dir(dir: &str, exts: &[&str]) -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(dir);
    let mut v: Vec<(String, String)> = std::fs::read_dir(&root)
        .unwrap_or_else(|e| panic!("{}: {e}", root.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension()
                .is_some_and(|x| exts.contains(&x.to_string_lossy().as_ref()))
        })
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

fn examples() -> Vec<(String, String)> {
    read_dir("examples", &["toml"])
}

fn motions() -> Vec<(String, String)> {
    read_dir("examples/data", &["csv", "mot", "sto"])
}

/// A replacement number: the shapes that broke the tool before (issue 19).
fn odd_number(x: f64, rng: &mut Rng) -> f64 {
    match rng.below(10) {
        0 => -x,
        1 => x * 10f64.powi(rng.below(301) as i32),
        2 => x * 10f64.powi(-(rng.below(301) as i32)),
        3 => f64::NAN,
        4 => f64::INFINITY,
        5 => f64::NEG_INFINITY,
        6 => 0.0,
        7 => 1e300,
        8 => 1e-300,
        _ => x + (rng.below(5) as f64 - 2.0),
    }
}

/// Mutates one value: a number, a type, or a part of an array or table.
fn mutate_value(v: &mut toml::Value, rng: &mut Rng) {
    use toml::Value as V;
    if rng.chance(0.12) {
        // a type changed
        *v = match rng.below(5) {
            0 => V::String("x".into()),
            1 => V::Boolean(true),
            2 => V::Array(vec![]),
            3 => V::Table(toml::Table::new()),
            _ => V::Float(4.0),
        };
        return;
    }
    match v {
        V::Float(x) => *x = odd_number(*x, rng),
        V::Integer(i) => {
            *v = match rng.below(5) {
                0 => V::Integer(-*i),
                1 => V::Integer(0),
                2 => V::Integer(i64::MAX),
                3 => V::Integer(i.saturating_mul(1000)),
                _ => V::Float(*i as f64 + 0.5),
            }
        }
        V::Array(a) if !a.is_empty() => match rng.below(4) {
            0 => {
                a.remove(rng.below(a.len()));
            }
            1 => a.push(a[0].clone()),
            _ => {
                let k = rng.below(a.len());
                mutate_value(&mut a[k], rng);
            }
        },
        V::Table(t) if !t.is_empty() => {
            let keys: Vec<String> = t.keys().cloned().collect();
            let k = &keys[rng.below(keys.len())];
            if rng.chance(0.25) {
                t.remove(k);
            } else {
                mutate_value(t.get_mut(k).unwrap(), rng);
            }
        }
        V::String(s) => {
            *s = match rng.below(3) {
                0 => String::new(),
                1 => format!("{s}x"),
                _ => "../../x".into(),
            }
        }
        V::Boolean(b) => *b = !*b,
        _ => *v = V::Float(f64::NAN),
    }
}

/// Deletes, doubles or cuts a line: syntax errors and duplicate keys.
fn mutate_text(src: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<&str> = src.lines().collect();
    if lines.is_empty() {
        return String::new();
    }
    let k = rng.below(lines.len());
    match rng.below(4) {
        0 => {
            lines.remove(k);
        }
        1 => lines.insert(k, lines[k]),
        2 => {
            let l = lines[k];
            let cut = l.char_indices().map(|(i, _)| i).nth(rng.below(l.len() + 1));
            lines[k] = &l[..cut.unwrap_or(l.len())];
        }
        _ => lines.insert(k, "= ["),
    }
    lines.join("\n")
}

/// One mutated scenario: one to three changes to the parsed example, or a line.
fn mutate_scenario(src: &str, rng: &mut Rng) -> String {
    if rng.chance(0.15) {
        return mutate_text(src, rng);
    }
    let mut v = toml::Value::Table(toml::from_str(src).expect("a shipped example parses"));
    for _ in 0..1 + rng.below(3) {
        mutate_value(&mut v, rng);
    }
    toml::to_string(&v).unwrap_or_default()
}

/// One mutated motion file: cells, rows or the header.
fn mutate_motion(src: &str, rng: &mut Rng) -> String {
    let sep = if src.contains('\t') { '\t' } else { ',' };
    let mut lines: Vec<String> = src.lines().map(String::from).collect();
    let first_row = lines
        .iter()
        .position(|l| l.starts_with("time"))
        .map_or(1, |h| h + 1);
    for _ in 0..1 + rng.below(3) {
        if lines.len() <= first_row {
            break;
        }
        let k = first_row + rng.below(lines.len() - first_row);
        match rng.below(8) {
            0 => {
                lines.remove(k);
            }
            1 => lines.insert(k, lines[k].clone()),
            2 => lines[first_row - 1] = lines[first_row - 1].replacen("q_", "x_", 1),
            3 => {
                // time steps collapsed to nothing
                let mut f: Vec<String> = lines[k].split(sep).map(String::from).collect();
                let prev: Vec<&str> = lines[k - 1].split(sep).collect();
                let t0: f64 = prev[0].trim().parse().unwrap_or(0.0);
                f[0] = format!("{:e}", t0 + 1e-300);
                lines[k] = f.join(&sep.to_string());
            }
            _ => {
                let mut f: Vec<String> = lines[k].split(sep).map(String::from).collect();
                let c = rng.below(f.len());
                let x: f64 = f[c].trim().parse().unwrap_or(1.0);
                f[c] = if rng.chance(0.1) {
                    "abc".into()
                } else {
                    format!("{:e}", odd_number(x, rng))
                };
                lines[k] = f.join(&sep.to_string());
            }
        }
    }
    lines.join("\n")
}

/// Runs case `seed` on `src` (mutated), timed; the outcome or the finding.
fn scenario_case(name: &str, src: &str, seed: u64) -> Result<Outcome, String> {
    let mut rng = Rng(seed);
    let text = mutate_scenario(src, &mut rng);
    let start = Instant::now();
    let out = std::panic::catch_unwind(|| fuzz::scenario(&text, true))
        .map_err(|_| "panic".to_string())
        .and_then(|r| r);
    let took = start.elapsed();
    let out = out.and_then(|o| {
        if took > BUDGET {
            Err(format!("took {took:?}"))
        } else {
            Ok(o)
        }
    });
    out.map_err(|f| format!("{name}, seed {seed}: {f}\n--- input ---\n{text}"))
}

fn motion_case(name: &str, src: &str, seed: u64) -> Result<Outcome, String> {
    let mut rng = Rng(seed);
    let text = mutate_motion(src, &mut rng);
    let ext = Path::new(name)
        .extension()
        .map(|e| e.to_string_lossy().into_owned());
    let start = Instant::now();
    let out = std::panic::catch_unwind(|| fuzz::motion(&text, name, ext.as_deref()))
        .map_err(|_| "panic".to_string())
        .and_then(|r| r);
    let took = start.elapsed();
    out.and_then(|o| {
        if took > BUDGET {
            Err(format!("took {took:?}"))
        } else {
            Ok(o)
        }
    })
    .map_err(|f| format!("{name}, seed {seed}: {f}"))
}

fn cases() -> u32 {
    std::env::var("SITSTAND_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600)
}

#[test]
fn mutated_examples_keep_the_input_properties() {
    let ex = examples();
    let mo = motions();
    assert!(ex.len() >= 17 && !mo.is_empty(), "{} examples", ex.len());
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    // a fixed generator: the same cases on every machine
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let n = ex.len() + mo.len();
    runner
        .run(&(0..n, any::<u64>()), |(i, seed)| {
            let r = match ex.get(i) {
                Some((name, src)) => scenario_case(name, src, seed),
                None => {
                    let (name, src) = &mo[i - ex.len()];
                    motion_case(name, src, seed)
                }
            };
            prop_assert!(r.is_ok(), "{}", r.unwrap_err());
            Ok(())
        })
        .unwrap();
}

/// The recorded run (docs/reliability.md): every example and motion in turn,
/// seeds 0, 1, 2, …; prints the outcomes and every finding.
#[test]
#[ignore = "10^4 cases: run by hand, see the module doc"]
fn seeded_fuzz_run() {
    let ex = examples();
    let mo = motions();
    let n = cases().max(1) as u64;
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut findings = Vec::new();
    let start = Instant::now();
    let mut slowest = (Duration::ZERO, String::new());
    for k in 0..n {
        let i = (k % (ex.len() + mo.len()) as u64) as usize;
        let case = Instant::now();
        let (kind, r) = match ex.get(i) {
            Some((name, src)) => ("scenario", scenario_case(name, src, k)),
            None => {
                let (name, src) = &mo[i - ex.len()];
                ("motion", motion_case(name, src, k))
            }
        };
        let took = case.elapsed();
        if took > slowest.0 {
            let name = ex.get(i).or_else(|| mo.get(i - ex.len())).unwrap();
            slowest = (took, format!("{}, seed {k}", name.0));
        }
        let key = match &r {
            Ok(o) => format!("{kind} {o:?}"),
            Err(_) => format!("{kind} finding"),
        };
        *counts.entry(key).or_default() += 1;
        if let Err(f) = r {
            findings.push(f);
        }
    }
    eprintln!(
        "{n} cases in {:.1} s; slowest {:.3} s ({})",
        start.elapsed().as_secs_f64(),
        slowest.0.as_secs_f64(),
        slowest.1
    );
    for (k, c) in &counts {
        eprintln!("{k}: {c}");
    }
    for f in &findings {
        eprintln!("FINDING {f}\n");
    }
    assert!(findings.is_empty(), "{} findings", findings.len());
}
