//! `sortie validate DIR|FILE`: check the missions in a directory as they will be flown.
//!
//! DIR holds a `plan.json` (for the airframes, their endurance and the reserve) and one
//! `<sortie>.waypoints` per sortie; the waypoints files are what is checked, so an edit made
//! in a ground station after planning is checked too. FILE may be one `.waypoints` file (its
//! directory's plan.json supplies the airframe) or a plan.json (its directory is checked).

use super::{Failure, Outcome};
use anyhow::anyhow;
use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use sortie::flight::{FlightOptions, endurance};
use sortie::formats::{self, flight_files::file_stem, wpl};
use std::path::{Path, PathBuf};

/// Check missions (plan.json + .waypoints files) against endurance and turn radius.
#[derive(clap::Args)]
pub struct Args {
    /// A plan directory, one of its .waypoints files, or its plan.json.
    path: PathBuf,
    /// Climb and descent angle (degrees) counted against endurance.
    #[arg(long, value_name = "DEGREES", default_value_t = 8.0)]
    climb_angle: f64,
}

fn read_items(path: &Path) -> Result<Vec<MISSION_ITEM_INT_DATA>, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))?;
    wpl::parse(&text).map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))
}

pub fn run(args: Args) -> Outcome {
    let p = &args.path;
    let (dir, only): (PathBuf, Option<String>) = if p.is_dir() {
        (p.clone(), None)
    } else if p.extension().is_some_and(|e| e == "waypoints") {
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned());
        (
            p.parent().map_or(PathBuf::from("."), Path::to_path_buf),
            stem,
        )
    } else if p.is_file() {
        (
            p.parent().map_or(PathBuf::from("."), Path::to_path_buf),
            None,
        )
    } else {
        return Err(Failure::input(anyhow!(
            "{}: no such directory or file",
            p.display()
        )));
    };
    let plan_path = if p.is_file() && p.extension().is_some_and(|e| e == "json") {
        p.clone()
    } else {
        dir.join("plan.json")
    };
    let plan = formats::read_plan(&plan_path).map_err(Failure::input)?;
    let mut missions = Vec::new();
    for s in &plan.sorties {
        let stem = file_stem(&s.id);
        if only.as_ref().is_some_and(|o| o != &stem) {
            continue;
        }
        let file = dir.join(format!("{stem}.waypoints"));
        missions.push((s.id.clone(), read_items(&file)?));
    }
    if let Some(o) = &only
        && missions.is_empty()
    {
        return Err(Failure::input(anyhow!(
            "{}: no sortie `{o}` in {}",
            p.display(),
            plan_path.display()
        )));
    }
    if !(args.climb_angle > 0.0 && args.climb_angle < 90.0) {
        return Err(Failure::input(anyhow!(
            "--climb-angle {}: it must lie strictly between 0 and 90 degrees",
            args.climb_angle
        )));
    }
    let opts = FlightOptions {
        climb_angle_deg: args.climb_angle,
        ..FlightOptions::default()
    };
    let report = endurance::check_plan(&plan, &missions, &opts);
    print!("{}", report.table(true));
    if report.passes() {
        println!("{} mission(s) pass", report.missions.len());
        Ok(())
    } else {
        let n = report.failures().count();
        Err(Failure::work(anyhow!(
            "{n} of {} mission(s) fail:\n{}",
            report.missions.len(),
            report.table(false)
        )))
    }
}
