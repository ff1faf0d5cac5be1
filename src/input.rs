//! Input errors shared by every TOML reader: each names the file, the key and
//! what is allowed, so a user can fix the file without reading the source.

use std::path::{Path, PathBuf};

/// An error in an input file (case or closure).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax, unknown key, unknown model or missing parameter (serde's
    /// message names the key and, for enums, the allowed values).
    #[error("{}: {}", path.display(), one_line(message))]
    Parse { path: PathBuf, message: String },
    /// A value outside its allowed range.
    #[error("{}: key `{key}` = {value}: {allowed}", path.display())]
    Range {
        path: PathBuf,
        key: String,
        value: String,
        allowed: String,
    },
}

/// Fold serde/toml's multi-line report (with its source excerpt) into one line.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with('|') && !l.chars().all(|c| c == '^' || c == ' ')
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Read and deserialize a TOML file, mapping every failure to [`InputError`].
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, InputError> {
    let text = std::fs::read_to_string(path).map_err(|source| InputError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_toml(path, &text)
}

/// Deserialize TOML text that came from `path`.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
) -> Result<T, InputError> {
    toml::from_str(text).map_err(|e| InputError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })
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
    let above = if lo_open { value > lo } else { value >= lo };
    let below = if hi_open { value < hi } else { value <= hi };
    if above && below && value.is_finite() {
        return Ok(());
    }
    let lb = if lo_open { '(' } else { '[' };
    let rb = if hi_open { ')' } else { ']' };
    Err(InputError::Range {
        path: path.to_owned(),
        key: key.to_owned(),
        value: value.to_string(),
        allowed: format!("allowed range is {lb}{lo}, {hi}{rb}"),
    })
}
