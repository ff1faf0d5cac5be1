//! Input errors shared by every TOML reader: each names the file, the key and
//! what is allowed, so a user can fix the file without reading the source.

use std::path::{Path, PathBuf};

/// An error in an input file (case or closure).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read. The I/O error is part of the message, not a chained
    /// source, so that `{:#}` (the CLI's error line) does not print it twice.
    #[error("{}: cannot read: {reason}", path.display())]
    Io {
        path: PathBuf,
        reason: std::io::Error,
    },
    /// A file derived from the inputs (the effective closure of a case) could not be written.
    #[error("{}: cannot write: {reason}", path.display())]
    Write {
        path: PathBuf,
        reason: std::io::Error,
    },
    /// TOML syntax, unknown key, unknown model or missing parameter (serde's
    /// message names the key and, for enums, the allowed values). Quoted parts
    /// longer than [`ECHO_MAX`] characters are cut.
    #[error("{}: {}", path.display(), cut_quoted(message))]
    Parse { path: PathBuf, message: String },
    /// A value outside its allowed range (the value is cut to [`ECHO_MAX`] characters).
    #[error("{}: key `{}` = {}: {allowed}", path.display(), cut(key), cut(value))]
    Range {
        path: PathBuf,
        key: String,
        value: String,
        allowed: String,
    },
}

/// Longest piece of user input echoed in an error: a megabyte-long string in a
/// file or on the command line is named by its start, not printed in full.
pub const ECHO_MAX: usize = 80;

/// `s` cut to [`ECHO_MAX`] characters, with "…" where it was cut.
pub fn cut(s: &str) -> std::borrow::Cow<'_, str> {
    match s.char_indices().nth(ECHO_MAX) {
        None => s.into(),
        Some((end, _)) => format!("{}…", &s[..end]).into(),
    }
}

/// `message` with every `quoted` part cut by [`cut`] (serde echoes keys, variants
/// and string values between backticks), and the whole cut to a few lines' worth.
fn cut_quoted(message: &str) -> String {
    let joined = message
        .split('`')
        .enumerate()
        .map(|(i, part)| if i % 2 == 1 { cut(part) } else { part.into() })
        .collect::<Vec<_>>()
        .join("`");
    match joined.char_indices().nth(4 * ECHO_MAX) {
        None => joined,
        Some((end, _)) => format!("{}…", &joined[..end]),
    }
}

/// A number as an error message shows it: the shortest text that reads back
/// as the same f64, in scientific form when very large or small (1e308, not
/// 309 digits).
pub fn compact(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// An allowed interval of a real parameter; finite values only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub lo_open: bool,
    pub hi: f64,
    pub hi_open: bool,
}

impl Interval {
    /// (lo, hi).
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: true,
            hi,
            hi_open: true,
        }
    }
    /// [lo, hi].
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
        }
    }
    /// (lo, hi].
    pub const fn open_closed(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: true,
            hi,
            hi_open: false,
        }
    }
    /// [lo, hi).
    pub const fn closed_open(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: false,
            hi,
            hi_open: true,
        }
    }
    /// Whether `v` is finite and inside.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below && v.is_finite()
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let lb = if self.lo_open { '(' } else { '[' };
        let rb = if self.hi_open { ')' } else { ']' };
        write!(f, "{lb}{}, {}{rb}", compact(self.lo), compact(self.hi))
    }
}

/// Checks the parameters of one table of one input file: every error names the
/// file and the dotted key (`radial.phi_c`). Each model family checks its own
/// parameters with one of these (validation lives next to the family).
#[derive(Clone, Copy, Debug)]
pub struct Checker<'a> {
    path: &'a Path,
    table: &'a str,
}

impl<'a> Checker<'a> {
    /// Keys of `table` (empty: top-level keys) in the file `path`.
    pub fn new(path: &'a Path, table: &'a str) -> Self {
        Self { path, table }
    }

    /// The same file, another table.
    pub fn table(&self, table: &'a str) -> Self {
        Self {
            path: self.path,
            table,
        }
    }

    /// The dotted key of `key` in this table.
    pub fn key(&self, key: &str) -> String {
        if self.table.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.table)
        }
    }

    /// `value` must lie in `allowed`.
    pub fn within(&self, key: &str, value: f64, allowed: Interval) -> Result<(), InputError> {
        if allowed.contains(value) {
            return Ok(());
        }
        Err(self.error(key, &compact(value), format!("allowed range is {allowed}")))
    }

    /// An error on `key` of this table, with the value shown and what is allowed.
    pub fn error(&self, key: &str, value: &str, allowed: impl Into<String>) -> InputError {
        InputError::Range {
            path: self.path.to_owned(),
            key: self.key(key),
            value: value.to_owned(),
            allowed: allowed.into(),
        }
    }
}

/// Fold toml's multi-line report into one line, dropping the source excerpt
/// (`3 | name = "x`, `  |    ^`) and toml's `in `key`` trailer: the line and
/// column, or the key, are already in the text.
fn one_line(message: &str) -> String {
    let excerpt = |l: &str| {
        let before_bar = l.split('|').next().unwrap_or("");
        l.contains('|') && before_bar.trim().chars().all(|c| c.is_ascii_digit())
    };
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !excerpt(l) && !l.starts_with("in `"))
        .collect::<Vec<_>>()
        .join(": ")
}

/// Read and deserialize a TOML file, mapping every failure to [`InputError`].
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, InputError> {
    let text = std::fs::read_to_string(path).map_err(|reason| InputError::Io {
        path: path.to_owned(),
        reason,
    })?;
    parse_toml(path, &text)
}

/// Deserialize TOML text that came from `path`: syntax errors carry toml's line
/// and column, value errors the dotted key (see [`from_table`]).
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
) -> Result<T, InputError> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| InputError::Parse {
            path: path.to_owned(),
            message: one_line(&e.to_string()),
        })?;
    from_table(path, table)
}

/// Deserialize an already parsed TOML table, naming the key of any error.
/// (Used after dispatching on a tag by hand, which keeps serde's key path
/// that an internally tagged enum would lose.)
pub fn from_table<T: serde::de::DeserializeOwned>(
    path: &Path,
    table: toml::Table,
) -> Result<T, InputError> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = e.path().to_string();
        let inner = one_line(&e.into_inner().to_string());
        InputError::Parse {
            path: path.to_owned(),
            message: if key == "." || key.is_empty() {
                inner
            } else {
                format!("key `{key}`: {inner}")
            },
        }
    })
}

/// Parse `value` as a TOML value; a bare word that is not TOML is a string.
fn parse_value(value: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(value.to_owned())),
        Err(_) => toml::Value::String(value.to_owned()),
    }
}

/// Set the dotted `key` of `table` to `value`, creating tables on the way.
pub fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts
        .pop()
        .filter(|s| !s.is_empty())
        .ok_or_else(|| format!("empty key in `{key}`"))?;
    let mut t = table;
    for p in parts {
        let entry = t
            .entry(p.to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` in `{key}` is not a table"))?;
    }
    t.insert(last.to_owned(), value);
    Ok(())
}

/// Apply command-line `KEY=VALUE` overrides (`--set`, dotted keys, values parsed
/// as TOML, a bare word taken as a string) to a parsed TOML table.
pub fn apply_overrides(
    path: &Path,
    table: &mut toml::Table,
    sets: &[String],
) -> Result<(), InputError> {
    for s in sets {
        let (key, value) = s.split_once('=').ok_or_else(|| InputError::Parse {
            path: path.to_owned(),
            message: format!("--set `{s}`: expected KEY=VALUE"),
        })?;
        set_dotted(table, key.trim(), parse_value(value.trim())).map_err(|message| {
            InputError::Parse {
                path: path.to_owned(),
                message: format!("--set `{s}`: {message}"),
            }
        })?;
    }
    Ok(())
}

/// Read a TOML file, apply `--set` overrides, deserialize (the overridden keys are
/// validated exactly like keys written in the file).
pub fn read_toml_with_overrides<T: serde::de::DeserializeOwned>(
    path: &Path,
    sets: &[String],
) -> Result<T, InputError> {
    let mut table: toml::Table = read_toml(path)?;
    apply_overrides(path, &mut table, sets)?;
    from_table(path, table)
}

/// Check `lo <= value <= hi` (bounds given as closed/open by `lo_open`/`hi_open`).
pub fn check_range(
    path: &Path,
    key: &str,
    value: f64,
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
) -> Result<(), InputError> {
    let allowed = Interval {
        lo,
        lo_open,
        hi,
        hi_open,
    };
    Checker::new(path, "").within(key, value, allowed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_overrides_parse_toml_values_and_bare_words() {
        let mut t: toml::Table = toml::from_str("[chute]\nangle_deg = 25.0\n").unwrap();
        apply_overrides(
            Path::new("c.toml"),
            &mut t,
            &[
                "chute.angle_deg=27.5".into(),
                "chute.base.slip.model=no-slip".into(),
            ],
        )
        .unwrap();
        assert_eq!(t["chute"]["angle_deg"].as_float(), Some(27.5));
        assert_eq!(
            t["chute"]["base"]["slip"]["model"].as_str(),
            Some("no-slip")
        );
        assert!(apply_overrides(Path::new("c.toml"), &mut t, &["novalue".into()]).is_err());
        assert!(
            apply_overrides(Path::new("c.toml"), &mut t, &["chute.angle_deg.x=1".into()]).is_err()
        );
    }
}
