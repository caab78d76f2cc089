//! Reading a term's keys from its scenario table, with errors that name the key.

use crate::model::Model;

/// The keys of one `[[cost]]` table not yet read. Every read removes its key, so
/// that [`Args::finish`] can refuse the keys nobody asked for (a misspelt key is
/// an error, not a silent default).
pub struct Args {
    table: toml::Table,
}

/// A term that can be built from its scenario keys.
pub trait FromArgs: Sized {
    /// Builds the term from its keys (each read removes it), resolving body and
    /// joint names on `model`; the error names the key.
    fn from_args(args: &mut Args, model: &Model) -> Result<Self, String>;
}

fn number(key: &str, v: &toml::Value) -> Result<f64, String> {
    match v {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(format!(
            "{key}: expected a number, found {}",
            other.type_str()
        )),
    }
}

/// An array of numbers, none NaN.
fn numbers(key: &str, v: &toml::Value) -> Result<Vec<f64>, String> {
    let toml::Value::Array(a) = v else {
        return Err(format!("{key}: expected an array, found {}", v.type_str()));
    };
    let v = a
        .iter()
        .enumerate()
        .map(|(i, x)| number(&format!("{key}[{i}]"), x))
        .collect::<Result<Vec<_>, _>>()?;
    match v.iter().position(|x| x.is_nan()) {
        Some(i) => Err(format!("{key}[{i}]: NaN")),
        None => Ok(v),
    }
}

impl Args {
    /// The keys of a `[[cost]]` table, none read yet.
    pub fn new(table: toml::Table) -> Self {
        Args { table }
    }

    /// A number (integer or float), `None` when the key is absent.
    pub fn f64(&mut self, key: &str) -> Result<Option<f64>, String> {
        match self.table.remove(key) {
            None => Ok(None),
            Some(v) => {
                let x = number(key, &v)?;
                if x.is_nan() {
                    return Err(format!("{key}: NaN"));
                }
                Ok(Some(x))
            }
        }
    }

    /// A number that must be there.
    pub fn required_f64(&mut self, key: &str) -> Result<f64, String> {
        self.f64(key)?.ok_or_else(|| format!("{key}: missing"))
    }

    /// An array of numbers (none NaN), `None` when absent.
    pub fn vec(&mut self, key: &str) -> Result<Option<Vec<f64>>, String> {
        self.table.remove(key).map(|v| numbers(key, &v)).transpose()
    }

    /// An array of numbers that must be there.
    pub fn required_vec(&mut self, key: &str) -> Result<Vec<f64>, String> {
        self.vec(key)?.ok_or_else(|| format!("{key}: missing"))
    }

    /// An array of `len` numbers.
    pub fn vec_of(&mut self, key: &str, len: usize) -> Result<Option<Vec<f64>>, String> {
        match self.vec(key)? {
            Some(v) if v.len() != len => Err(format!("{key}: {} values, expected {len}", v.len())),
            v => Ok(v),
        }
    }

    /// An array of arrays, each of `len` numbers (rows of a recorded path).
    pub fn rows(&mut self, key: &str, len: usize) -> Result<Vec<Vec<f64>>, String> {
        match self.table.remove(key) {
            None => Err(format!("{key}: missing")),
            Some(toml::Value::Array(a)) => a
                .iter()
                .enumerate()
                .map(|(i, row)| {
                    let v = numbers(&format!("{key}[{i}]"), row)?;
                    if v.len() == len {
                        Ok(v)
                    } else {
                        Err(format!("{key}[{i}]: {} values, expected {len}", v.len()))
                    }
                })
                .collect(),
            Some(other) => Err(format!(
                "{key}: expected an array, found {}",
                other.type_str()
            )),
        }
    }

    /// A string, `None` when absent.
    pub fn string(&mut self, key: &str) -> Result<Option<String>, String> {
        match self.table.remove(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(format!(
                "{key}: expected a string, found {}",
                other.type_str()
            )),
        }
    }

    /// A boolean, `None` when absent.
    pub fn bool(&mut self, key: &str) -> Result<Option<bool>, String> {
        match self.table.remove(key) {
            None => Ok(None),
            Some(toml::Value::Boolean(b)) => Ok(Some(b)),
            Some(other) => Err(format!(
                "{key}: expected true or false, found {}",
                other.type_str()
            )),
        }
    }

    /// A body of the model by name.
    pub fn body(&mut self, key: &str, model: &Model) -> Result<usize, String> {
        let name = self.string(key)?.ok_or_else(|| format!("{key}: missing"))?;
        model.body(&name).ok_or_else(|| {
            let names: Vec<&str> = model.bodies.iter().map(|b| b.name.as_str()).collect();
            format!(
                "{key}: no body `{name}` in the model; its bodies are {}",
                names.join(", ")
            )
        })
    }

    /// Errors on any key left unread.
    pub fn finish(self) -> Result<(), String> {
        self.finish_for("this term")
    }

    /// Errors on any key left unread, saying whose keys these are (`what`: "this
    /// term", "device `wall_bar`").
    pub fn finish_for(self, what: &str) -> Result<(), String> {
        match self.table.keys().next() {
            None => Ok(()),
            Some(k) => Err(format!("{k}: unknown key for {what}")),
        }
    }
}
