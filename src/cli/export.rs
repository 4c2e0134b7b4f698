//! `sortie export PLAN.json --out DIR`: rebuild every flight file of a saved plan.

use super::{Failure, Outcome};
use anyhow::anyhow;
use sortie::flight::FlightOptions;
use sortie::formats::{self, FormatsError};
use sortie::units::Metres;
use std::path::PathBuf;

/// How missions are shaped (shared by `plan`, `export` and `validate`).
#[derive(clap::Args, Clone, Debug)]
pub struct FlightArgs {
    /// Greatest distance (m) between the polyline given to the autopilot and the Dubins curve.
    #[arg(long, value_name = "METRES", default_value_t = 5.0)]
    pub arc_tolerance: f64,
    /// Sampled headings per waypoint in the heading search (16 or more).
    #[arg(long, value_name = "N", default_value_t = 32)]
    pub headings: usize,
    /// Climb and descent angle (degrees): the take-off climb-out and the climb counted
    /// against endurance.
    #[arg(long, value_name = "DEGREES", default_value_t = 8.0)]
    pub climb_angle: f64,
}

impl FlightArgs {
    /// The options, each flag checked against its range (before any work, naming the flag).
    pub fn options(&self) -> Result<FlightOptions, Failure> {
        use sortie::limits::{ARC_TOLERANCE_M, HEADINGS, show};
        if !ARC_TOLERANCE_M.contains(self.arc_tolerance) {
            return Err(Failure::input(anyhow!(
                "--arc-tolerance {}",
                ARC_TOLERANCE_M.refusal(self.arc_tolerance, "it")
            )));
        }
        let (lo, hi) = HEADINGS;
        if !(lo..=hi).contains(&self.headings) {
            return Err(Failure::input(anyhow!(
                "--headings {}: it must be within {lo}..={hi} (16 or more recommended)",
                self.headings
            )));
        }
        if !(self.climb_angle > 0.0 && self.climb_angle < 90.0) {
            return Err(Failure::input(anyhow!(
                "--climb-angle {}°: it must lie strictly between 0 and 90",
                show(self.climb_angle)
            )));
        }
        Ok(FlightOptions {
            arc_tolerance: Metres(self.arc_tolerance),
            headings: self.headings,
            climb_angle_deg: self.climb_angle,
            ..FlightOptions::default()
        })
    }
}

/// Rebuild the .plan, .waypoints, plan.geojson and map.svg files of a saved plan.
#[derive(clap::Args)]
pub struct Args {
    /// The plan (plan.json written by `sortie plan`).
    plan: PathBuf,
    /// Directory to write the flight files into: <sortie>.plan and <sortie>.waypoints per
    /// sortie, plan.geojson and map.svg (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    flight: FlightArgs,
}

/// Map a formats error to its exit code: refusals are the work failing (1), the rest input (2).
pub fn failure(e: FormatsError) -> Failure {
    match e {
        FormatsError::Refused(_) => Failure::work(e),
        FormatsError::Io { .. } => Failure::work(e),
        _ => Failure::input(e),
    }
}

/// Why `--out DIR` cannot take a plan, with what to do instead.
pub fn out_dir_failure(e: formats::out_dir::OutDirError) -> Failure {
    use formats::out_dir::OutDirError;
    let hint = match &e {
        OutDirError::NotADirectory(_) => {
            "give --out a directory: a missing or empty one, or one holding a previous plan"
        }
        OutDirError::Strays { .. } => "give --out a new directory, or move the files named",
        OutDirError::Unreadable { .. } => {
            "give --out a new directory, or remove the broken plan.json if the plan is not needed"
        }
        OutDirError::CannotCreate { .. } => {
            "give --out a directory in a place you can write to, e.g. under your home or the working directory"
        }
        OutDirError::Io { .. } => "check the directory's permissions",
    };
    Failure::input(e).hint(hint)
}

pub fn run(args: Args) -> Outcome {
    if args.plan.is_dir() {
        let inside = args.plan.join("plan.json");
        return Err(Failure::input(anyhow!(
            "{}: is a directory; export reads a plan.json",
            args.plan.display()
        ))
        .hint(format!("sortie export {} --out DIR", inside.display())));
    }
    let flight = args.flight.options()?;
    let plan = formats::read_plan(&args.plan).map_err(Failure::input)?;
    // As `plan` does: the directory holds one plan, never strays mixed with it.
    let out = formats::out_dir::claim(&args.out).map_err(out_dir_failure)?;
    let (written, report) =
        formats::write_flight_files(&plan, &flight, &args.out).map_err(|e| match e {
            FormatsError::Refused(r) => Failure::work(anyhow!(
                "{}: missions fail the pre-takeoff checks; nothing was written to {}:\n{}",
                args.plan.display(),
                args.out.display(),
                r.table(false)
            )),
            // A sortie that cannot be flown is the plan file's fault: say which file.
            e @ (FormatsError::Flight(_) | FormatsError::NameClash { .. }) => {
                Failure::input(anyhow!("{}: {e}", args.plan.display()))
            }
            e => failure(e),
        })?;
    let names: Vec<String> = written
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    out.remove_previous(&names).map_err(Failure::work)?;
    print!("{}", report.table(true));
    for w in report.warnings() {
        eprintln!("warning: {w}");
    }
    println!("wrote {} files to {}", written.len(), args.out.display());
    Ok(())
}
