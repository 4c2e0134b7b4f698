//! `sortie sitl up --fleet FLEET.toml`: start one mock autopilot per fleet vehicle (the Python
//! mock in `sitl/`), so the whole flow can be tried on one machine. A thin wrapper: it
//! provisions `sitl/.venv` with `sitl/setup.sh`, then becomes `sitl/fleet_up.py` (which runs
//! until Ctrl-C or SIGTERM and stops its mocks).

use super::{Failure, Outcome};
use anyhow::anyhow;
use std::path::PathBuf;
use std::process::Command;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Sub,
}

#[derive(clap::Subcommand)]
enum Sub {
    /// Start one mock per vehicle of the fleet file and keep them running (Ctrl-C stops them).
    Up {
        #[arg(long, value_name = "FLEET.toml")]
        fleet: PathBuf,
        /// The sitl directory of a sortie checkout.
        #[arg(long, default_value = "sitl")]
        sitl_dir: PathBuf,
        /// Further options passed to every mock (e.g. --drop 0.2 --fly).
        #[arg(last = true)]
        mock_args: Vec<String>,
    },
}

pub fn run(args: Args) -> Outcome {
    let Sub::Up {
        fleet,
        sitl_dir,
        mock_args,
    } = args.command;
    if !fleet.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: no such fleet file",
            fleet.display()
        )));
    }
    let setup = sitl_dir.join("setup.sh");
    let script = sitl_dir.join("fleet_up.py");
    if !setup.is_file() || !script.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: not a sortie sitl directory (needs setup.sh and fleet_up.py); give --sitl-dir",
            sitl_dir.display()
        )));
    }
    let status = Command::new("bash")
        .arg(&setup)
        .status()
        .map_err(|e| Failure::work(anyhow!("{}: {e}", setup.display())))?;
    if !status.success() {
        return Err(Failure::work(anyhow!(
            "{} failed ({status})",
            setup.display()
        )));
    }
    let mut cmd = Command::new(sitl_dir.join(".venv/bin/python"));
    cmd.arg(&script).arg("--fleet").arg(&fleet);
    if !mock_args.is_empty() {
        cmd.arg("--").args(&mock_args);
    }
    run_launcher(cmd, &script)
}

/// Become the launcher (Unix), so signals meant for `sortie sitl up` reach it and its mocks.
#[cfg(unix)]
fn run_launcher(mut cmd: Command, script: &std::path::Path) -> Outcome {
    use std::os::unix::process::CommandExt;
    let e = cmd.exec();
    Err(Failure::work(anyhow!("{}: {e}", script.display())))
}

#[cfg(not(unix))]
fn run_launcher(mut cmd: Command, script: &std::path::Path) -> Outcome {
    let status = cmd
        .status()
        .map_err(|e| Failure::work(anyhow!("{}: {e}", script.display())))?;
    if status.success() {
        Ok(())
    } else {
        Err(Failure::work(anyhow!(
            "{} ended with {status}",
            script.display()
        )))
    }
}
