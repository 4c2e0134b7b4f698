//! `sortie validate DIR|FILE`: check missions as they will be flown.
//!
//! DIR holds a `plan.json` (for the airframes, their endurance and the reserve) and one
//! `<sortie>.waypoints` per sortie; the waypoints files are what is checked, so an edit made
//! in a ground station after planning is checked too. FILE may be a plan.json (its directory
//! is checked) or one mission, `.waypoints` (QGC WPL 110) or `.plan` (QGroundControl JSON).
//! A mission file is checked against the airframe that `--scenario SCENARIO --airframe TYPE`
//! or the airframe flags (`--speed-kmh`, ...) describe; without them, against its sortie in the
//! plan.json beside it. That way a mission edited in QGroundControl or Mission Planner, or read
//! back from a vehicle, is checked as a planned one is.

use super::airframe_args::{AirframeArgs, read_mission};
use super::{Failure, Outcome};
use anyhow::anyhow;
use sortie::flight::FlightOptions;
use sortie::flight::endurance::{self, CheckOptions, Report};
use sortie::formats::{self, flight_files::file_stem};
use std::path::{Path, PathBuf};

/// Check missions against endurance, turn radius and bank before takeoff.
#[derive(clap::Args)]
pub struct Args {
    /// A plan directory, its plan.json, or one mission (.waypoints or .plan).
    path: PathBuf,
    #[command(flatten)]
    airframe: AirframeArgs,
    /// Climb and descent angle (degrees) counted against endurance.
    #[arg(long, value_name = "DEGREES", default_value_t = 8.0)]
    climb_angle: f64,
}

pub fn run(args: Args) -> Outcome {
    if !(args.climb_angle > 0.0 && args.climb_angle < 90.0) {
        return Err(Failure::input(anyhow!(
            "--climb-angle {}: it must lie strictly between 0 and 90 degrees",
            sortie::limits::show(args.climb_angle)
        )));
    }
    let flight = FlightOptions {
        climb_angle_deg: args.climb_angle,
        ..FlightOptions::default()
    };
    let p = &args.path;
    if p.is_dir() {
        if args.airframe.describes_airframe() {
            return Err(Failure::input(anyhow!(
                "{}: a plan directory's plan.json says which airframe flies what; --scenario, --airframe and the airframe flags are for one mission file",
                p.display()
            )));
        }
        return validate_plan(&p.join("plan.json"), p, None, &args, &flight);
    }
    if !p.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: no such directory or file",
            p.display()
        )));
    }
    let dir = p.parent().map_or(PathBuf::from("."), Path::to_path_buf);
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir
    };
    if p.extension().is_some_and(|e| e == "json") && !args.airframe.describes_airframe() {
        return validate_plan(p, &dir, None, &args, &flight);
    }
    if args.airframe.describes_airframe() {
        return validate_lone(p, &args, &flight);
    }
    let beside = dir.join("plan.json");
    if !beside.exists() {
        return Err(Failure::input(anyhow!(
            "{}: no plan.json beside it to say which airframe flies this mission; pass \
             --scenario SCENARIO.toml --airframe TYPE, or the airframe's figures: --speed-kmh, \
             --endurance-h and --turn-radius-m (and --max-bank-deg, default 45, --reserve, \
             default 0.10)",
            p.display()
        )));
    }
    validate_plan(&beside, &dir, Some(p), &args, &flight)
}

/// Check the missions of the plan at `plan_path` (the files in `dir`), or only `only`.
fn validate_plan(
    plan_path: &Path,
    dir: &Path,
    only: Option<&Path>,
    args: &Args,
    flight: &FlightOptions,
) -> Outcome {
    let mut plan = formats::read_plan(plan_path).map_err(Failure::input)?;
    plan.scenario.options.strict |= args.airframe.strict;
    let stem_of = |p: &Path| p.file_stem().map(|s| s.to_string_lossy().into_owned());
    let only_stem = only.and_then(stem_of);
    let mut missions = Vec::new();
    for (i, s) in plan.sorties.iter().enumerate() {
        let stem = file_stem(&s.id);
        match (only, &only_stem) {
            (Some(file), Some(o)) if o == &stem => {
                missions.push((s.id.clone(), read_mission(file)?))
            }
            (Some(_), _) => {}
            (None, _) => {
                let file = dir.join(format!("{stem}.waypoints"));
                // Said so, as the missing file alone does not say why it was looked for.
                if !file.exists() {
                    return Err(Failure::input(anyhow!(
                        "{}: sorties[{i}] `{}`: its mission {} is missing (write the plan again with `sortie plan` or `sortie export`)",
                        plan_path.display(),
                        s.id,
                        file.display(),
                    )));
                }
                missions.push((s.id.clone(), read_mission(&file)?));
            }
        }
    }
    if let Some(file) = only
        && missions.is_empty()
    {
        return Err(Failure::input(anyhow!(
            "{}: no sortie `{}` in {}; to check it on its own, pass --scenario SCENARIO.toml --airframe TYPE or the airframe's figures (--speed-kmh, --endurance-h, --turn-radius-m)",
            file.display(),
            only_stem.unwrap_or_default(),
            plan_path.display()
        )));
    }
    verdict(endurance::check_plan(&plan, &missions, flight))
}

/// Check one mission file against the airframe the arguments describe.
fn validate_lone(file: &Path, args: &Args, flight: &FlightOptions) -> Outcome {
    let (limits, reserve_fraction, strict) = args.airframe.limits(file)?;
    let items = read_mission(file)?;
    let sortie = file
        .file_stem()
        .map_or_else(|| "mission".into(), |s| s.to_string_lossy().into_owned());
    let opts = CheckOptions {
        reserve_fraction,
        strict,
        climb_angle_deg: flight.climb_angle_deg,
    };
    let check = endurance::check_mission(&sortie, "-", &limits, &items, &opts);
    verdict(Report {
        missions: vec![check],
        reserve_fraction,
    })
}

/// Print the table and the warnings; exit 1 with the failures when any mission fails.
fn verdict(report: Report) -> Outcome {
    print!("{}", report.table(true));
    for w in report.warnings() {
        eprintln!("warning: {w}");
    }
    if report.passes() {
        let n = report.missions.len();
        println!(
            "{} {}",
            sortie::words::of(n, "mission"),
            if n == 1 { "passes" } else { "pass" }
        );
        Ok(())
    } else {
        let n = report.failures().count();
        Err(Failure::work(anyhow!(
            "{n} of {} {}:\n{}",
            sortie::words::of(report.missions.len(), "mission"),
            if n == 1 { "fails" } else { "fail" },
            report.table(false)
        )))
    }
}
