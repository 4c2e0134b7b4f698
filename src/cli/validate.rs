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

use super::{Failure, Outcome};
use anyhow::anyhow;
use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use sortie::flight::endurance::{self, AirframeLimits, CheckOptions, Report};
use sortie::flight::{FlightOptions, bank};
use sortie::formats::{self, flight_files::file_stem, qgc_plan, wpl};
use sortie::scenario::limits;
use sortie::units::{Degrees, Hours, KmPerHour, Metres};
use std::path::{Path, PathBuf};

/// Check missions against endurance, turn radius and bank before takeoff.
#[derive(clap::Args)]
pub struct Args {
    /// A plan directory, its plan.json, or one mission (.waypoints or .plan).
    path: PathBuf,
    /// For one mission: the scenario whose airframe type flies it (with --airframe).
    #[arg(long, value_name = "SCENARIO.toml", requires = "airframe")]
    scenario: Option<PathBuf>,
    /// For one mission: the airframe type (in --scenario) that flies it.
    #[arg(long, value_name = "TYPE", requires = "scenario")]
    airframe: Option<String>,
    /// For one mission: cruise speed, km/h (the speed where the mission sets none).
    #[arg(long, value_name = "KMH")]
    speed_kmh: Option<f64>,
    /// For one mission: endurance, hours.
    #[arg(long, value_name = "HOURS")]
    endurance_h: Option<f64>,
    /// For one mission: the airframe's minimum turn radius, metres.
    #[arg(long, value_name = "METRES")]
    turn_radius_m: Option<f64>,
    /// For one mission: the steepest bank the airframe flies, degrees (default 45).
    #[arg(long, value_name = "DEGREES")]
    max_bank_deg: Option<f64>,
    /// For one mission: share of endurance kept in reserve (default: the scenario's, else 0.10).
    #[arg(long, value_name = "FRACTION")]
    reserve: Option<f64>,
    /// Fail missions whose turns need more bank than the airframe's limit (default: the
    /// plan's or scenario's `strict` option).
    #[arg(long)]
    strict: bool,
    /// Climb and descent angle (degrees) counted against endurance.
    #[arg(long, value_name = "DEGREES", default_value_t = 8.0)]
    climb_angle: f64,
}

impl Args {
    /// Whether the airframe of a lone mission is given on the command line.
    fn describes_airframe(&self) -> bool {
        self.scenario.is_some()
            || self.speed_kmh.is_some()
            || self.endurance_h.is_some()
            || self.turn_radius_m.is_some()
            || self.max_bank_deg.is_some()
            || self.reserve.is_some()
    }
}

fn read_items(path: &Path) -> Result<Vec<MISSION_ITEM_INT_DATA>, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))?;
    let bad = |e: &dyn std::fmt::Display| Failure::input(anyhow!("{}: {e}", path.display()));
    // By content, not name: Mission Planner saves WPL files as .txt too.
    if text.trim_start().starts_with('{') {
        qgc_plan::parse(&text).map_err(|e| bad(&e))
    } else {
        wpl::parse(&text).map_err(|e| bad(&e))
    }
}

pub fn run(args: Args) -> Outcome {
    if !(args.climb_angle > 0.0 && args.climb_angle < 90.0) {
        return Err(Failure::input(anyhow!(
            "--climb-angle {}: it must lie strictly between 0 and 90 degrees",
            args.climb_angle
        )));
    }
    let flight = FlightOptions {
        climb_angle_deg: args.climb_angle,
        ..FlightOptions::default()
    };
    let p = &args.path;
    if p.is_dir() {
        if args.describes_airframe() {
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
    if p.extension().is_some_and(|e| e == "json") && !args.describes_airframe() {
        return validate_plan(p, &dir, None, &args, &flight);
    }
    if args.describes_airframe() {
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
    plan.scenario.options.strict |= args.strict;
    let stem_of = |p: &Path| p.file_stem().map(|s| s.to_string_lossy().into_owned());
    let only_stem = only.and_then(stem_of);
    let mut missions = Vec::new();
    for s in &plan.sorties {
        let stem = file_stem(&s.id);
        match (only, &only_stem) {
            (Some(file), Some(o)) if o == &stem => missions.push((s.id.clone(), read_items(file)?)),
            (Some(_), _) => {}
            (None, _) => {
                let file = dir.join(format!("{stem}.waypoints"));
                missions.push((s.id.clone(), read_items(&file)?));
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

/// The airframe of a lone mission: the scenario's type, then the flags over it.
fn limits_of(args: &Args) -> Result<(AirframeLimits, f64, bool), Failure> {
    let input = |m: String| Failure::input(anyhow!(m));
    let (mut name, mut speed, mut endurance, mut radius, mut max_bank, mut reserve, mut strict) =
        ("-".to_owned(), None, None, None, None, 0.10, false);
    if let (Some(path), Some(ty)) = (&args.scenario, &args.airframe) {
        let sc = sortie::scenario::load(path).map_err(Failure::input)?;
        let af = sc.airframe(ty).ok_or_else(|| {
            let known: Vec<&str> = sc.airframes.iter().map(|a| a.name.as_str()).collect();
            input(format!(
                "--airframe {ty}: {} defines no such airframe type (it defines: {})",
                path.display(),
                known.join(", ")
            ))
        })?;
        name = af.name.clone();
        (speed, endurance, radius) = (
            Some(af.speed.0),
            Some(af.endurance.0),
            Some(af.turn_radius.0),
        );
        max_bank = Some(af.max_bank.0);
        reserve = sc.options.reserve_fraction;
        strict = sc.options.strict;
    }
    let speed = args.speed_kmh.or(speed);
    let endurance = args.endurance_h.or(endurance);
    let radius = args.turn_radius_m.or(radius);
    let max_bank = args
        .max_bank_deg
        .or(max_bank)
        .unwrap_or(bank::DEFAULT_MAX_BANK.0);
    let reserve = args.reserve.unwrap_or(reserve);
    let missing: Vec<&str> = [
        (speed.is_none(), "--speed-kmh"),
        (endurance.is_none(), "--endurance-h"),
        (radius.is_none(), "--turn-radius-m"),
    ]
    .into_iter()
    .filter_map(|(m, f)| m.then_some(f))
    .collect();
    let (Some(speed), Some(endurance), Some(radius)) = (speed, endurance, radius) else {
        return Err(input(format!(
            "{}: the airframe is not fully described: give {} (or --scenario SCENARIO.toml --airframe TYPE)",
            args.path.display(),
            missing.join(", ")
        )));
    };
    let within = |flag: &str, v: f64, lo: f64, lo_inclusive: bool, hi: f64, unit: &str| {
        let above_lo = if lo_inclusive { v >= lo } else { v > lo };
        if v.is_finite() && above_lo && v <= hi {
            Ok(())
        } else {
            let open = if lo_inclusive { "" } else { "above " };
            Err(input(format!(
                "{flag} {v}: must be {open}{lo} to {hi} {unit}"
            )))
        }
    };
    within("--speed-kmh", speed, 0.0, false, limits::SPEED_KMH, "km/h")?;
    within(
        "--endurance-h",
        endurance,
        0.0,
        false,
        limits::ENDURANCE_H,
        "h",
    )?;
    let (r_lo, r_hi) = limits::TURN_RADIUS_M;
    within("--turn-radius-m", radius, r_lo, true, r_hi, "m")?;
    within(
        "--max-bank-deg",
        max_bank,
        0.0,
        false,
        bank::MAX_BANK_LIMIT.0,
        "degrees",
    )?;
    if !(reserve.is_finite() && (0.0..1.0).contains(&reserve)) {
        return Err(input(format!(
            "--reserve {reserve}: must be at least 0 and below 1 (0.1 = 10 %)"
        )));
    }
    let limits = AirframeLimits {
        airframe_type: name,
        cruise: KmPerHour(speed),
        endurance: Hours(endurance),
        turn_radius: Metres(radius),
        max_bank: Degrees(max_bank),
    };
    Ok((limits, reserve, strict || args.strict))
}

/// Check one mission file against the airframe the arguments describe.
fn validate_lone(file: &Path, args: &Args, flight: &FlightOptions) -> Outcome {
    let (limits, reserve_fraction, strict) = limits_of(args)?;
    let items = read_items(file)?;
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
