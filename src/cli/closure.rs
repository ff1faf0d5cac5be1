//! `granflow closure ...` (in progress).
use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum ClosureCommand {}

pub fn run(c: ClosureCommand) -> anyhow::Result<()> {
    match c {}
}
