//! `sortie check SCENARIO`: load and validate a scenario, print a summary.

use super::{Failure, Outcome};
use std::path::PathBuf;

/// Validate a scenario file and summarise it.
#[derive(clap::Args)]
pub struct Args {
    /// The scenario (TOML).
    scenario: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Outcome {
    let _ = args.json;
    Err(Failure::input(anyhow::anyhow!(
        "{}: scenario loading is not written yet",
        args.scenario.display()
    )))
}
