//! `granflow dem ...`: placeholder until the DEM shear cell (issue 3) lands.
use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum DemCommand {}

pub fn run(c: DemCommand) -> anyhow::Result<()> {
    match c {}
}
