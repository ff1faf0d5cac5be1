//! The `granflow` binary: parse the command line, call the library, print errors.

use clap::Parser;

fn main() {
    let cli = granflow::cli::Cli::parse();
    granflow::interrupt::install();
    if let Err(e) = granflow::cli::dispatch(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
