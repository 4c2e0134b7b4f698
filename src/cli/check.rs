//! `sortie check SCENARIO`: load and validate a scenario, print a summary, and warn (on
//! stderr, exit 0) about what is doubtful but plannable.

use super::{Failure, Outcome};
use serde::Serialize;
use sortie::scenario::{self, Scenario, Warning};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Validate a scenario file and summarise it (bases, fleet, groups, targets, extent).
#[derive(clap::Args)]
pub struct Args {
    /// The scenario (TOML).
    scenario: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Summary {
    name: String,
    bases: usize,
    /// Airframes owned by all bases, by airframe type.
    fleet: BTreeMap<String, u32>,
    groups: usize,
    targets: usize,
    sensors: Vec<String>,
    required_sensors: Vec<String>,
    /// Bounding box of bases, radars and targets in the local plane, km.
    extent_km: Extent,
    /// The warnings, as printed on stderr (`FILE:LINE:COL: item: field: what`).
    warnings: Vec<String>,
}

#[derive(Serialize)]
struct Extent {
    min_x: f64,
    min_y: f64,
    max_x: f64,
    max_y: f64,
    width: f64,
    height: f64,
}

fn summarise(s: &Scenario) -> Summary {
    let points = s
        .bases
        .iter()
        .map(|b| b.position)
        .chain(s.groups.iter().map(|g| g.radar.position))
        .chain(
            s.groups
                .iter()
                .flat_map(|g| g.targets.iter().map(|t| t.position)),
        );
    let (mut min_x, mut min_y, mut max_x, mut max_y) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in points {
        (min_x, min_y) = (min_x.min(p.x), min_y.min(p.y));
        (max_x, max_y) = (max_x.max(p.x), max_y.max(p.y));
    }
    Summary {
        name: s.name.clone(),
        bases: s.bases.len(),
        fleet: s
            .airframes
            .iter()
            .map(|a| (a.name.clone(), s.fleet_size(&a.name)))
            .collect(),
        groups: s.groups.len(),
        targets: s.target_count(),
        sensors: s.sensors.iter().map(|x| x.name.clone()).collect(),
        required_sensors: s.required_sensors.clone(),
        extent_km: Extent {
            min_x,
            min_y,
            max_x,
            max_y,
            width: max_x - min_x,
            height: max_y - min_y,
        },
        warnings: Vec::new(),
    }
}

/// Print a scenario's warnings on stderr, as `warning: FILE:LINE:COL: item: field: what`.
pub fn print_warnings<'a>(path: &Path, warnings: impl IntoIterator<Item = &'a Warning>) {
    for w in warnings {
        eprintln!("warning: {}", w.at.in_file(path));
    }
}

pub fn run(args: Args) -> Outcome {
    let loaded = scenario::load_with_warnings(&args.scenario).map_err(Failure::input)?;
    print_warnings(&args.scenario, &loaded.warnings);
    let scenario = loaded.scenario;
    let mut s = summarise(&scenario);
    s.warnings = loaded
        .warnings
        .iter()
        .map(|w| w.at.in_file(&args.scenario))
        .collect();
    if args.json {
        let text = serde_json::to_string_pretty(&s).map_err(Failure::work)?;
        println!("{text}");
        return Ok(());
    }
    let fleet: Vec<String> = s.fleet.iter().map(|(t, n)| format!("{n} × {t}")).collect();
    let e = &s.extent_km;
    println!("{}: ok", args.scenario.display());
    println!("  scenario  {}", s.name);
    println!("  bases     {}", s.bases);
    println!("  fleet     {}", fleet.join(", "));
    println!(
        "  subgroups {} (target subgroups: one radar each)",
        s.groups
    );
    println!("  targets   {}", s.targets);
    println!(
        "  sensors   {} (every target observed by {})",
        s.sensors.join(", "),
        s.required_sensors.join(" and ")
    );
    println!(
        "  extent    {:.1} × {:.1} km (x {:.1}..{:.1}, y {:.1}..{:.1})",
        e.width, e.height, e.min_x, e.max_x, e.min_y, e.max_y
    );
    Ok(())
}
