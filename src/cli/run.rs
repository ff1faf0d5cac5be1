//! `granflow run` and `granflow compare`: placeholder until the FV solver (issue 4) lands.
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Case file (TOML).
    pub case: PathBuf,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Case file (TOML).
    pub case: PathBuf,
}

pub fn run(a: RunArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "{}: the continuum solver is not built yet",
        a.case.display()
    )
}

pub fn compare(a: CompareArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "{}: the continuum solver is not built yet",
        a.case.display()
    )
}
