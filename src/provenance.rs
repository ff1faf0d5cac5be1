//! Provenance records: every output file says what produced it.

use serde::Serialize;

/// What produced a result: program version, the command line, the inputs.
#[derive(Clone, Debug, Serialize)]
pub struct Provenance {
    /// `granflow` and its version.
    pub program: String,
    /// The command line as typed.
    pub command: Vec<String>,
    /// Seconds since the Unix epoch when the record was made.
    pub created_unix: u64,
}

impl Provenance {
    /// A record for the running process.
    pub fn now() -> Self {
        Self {
            program: format!("granflow {}", env!("CARGO_PKG_VERSION")),
            command: std::env::args().collect(),
            created_unix: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        }
    }
}
