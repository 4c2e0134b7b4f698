//! `sortie upload DIR --fleet FLEET.toml [--verify]`: fly each vehicle's mission
//! (`DIR/<id>.waypoints`) onto it, all vehicles at once, and print a table of the results.
//!
//! DIR's plan.json is the manifest: only the sorties it lists are sent, a fleet entry for any
//! other id is refused, and a sortie no vehicle is given is named. Before anything goes to a
//! vehicle every mission passes the checks `sortie validate` runs (endurance with reserve on
//! the flown length, the turn at every item), and each vehicle is asked where it stands and
//! what it can fly (`link::probe`, `flight::vehicle`). A failed check sends nothing to that
//! vehicle; `--no-checks` sends anyway and says so in the table.
//!
//! A lone mission file (`.waypoints` or `.plan`, edited in a ground station or read back from a
//! vehicle) goes to one vehicle after the same checks, against the airframe that
//! `--scenario S --airframe TYPE` or the airframe flags describe, as `sortie validate FILE`.

use super::airframe_args::{AirframeArgs, read_mission};
use super::link_args::{LinkArgs, runtime};
use super::{Failure, Outcome};
use anyhow::anyhow;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use sortie::flight::FlightOptions;
use sortie::flight::endurance::{self, CheckOptions, Report};
use sortie::formats::{self, fleet, flight_files::file_stem, wpl};
use sortie::link::fleet::{Checks, Event, Events, Job, Stage, upload_all};
use sortie::plan::Plan;
use sortie::units::Metres;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(clap::Args)]
pub struct Args {
    /// The plan's output directory (its plan.json and one `<sortie>.waypoints` per sortie), or
    /// one mission file (.waypoints or .plan) for one vehicle.
    dir: PathBuf,
    /// The fleet file (TOML): vehicle ids, endpoints and system ids.
    #[arg(long, value_name = "FLEET.toml")]
    fleet: Option<PathBuf>,
    /// One more vehicle, ID=URL (ID a sortie id of the plan; its system id is the first heard).
    #[arg(long = "vehicle", value_name = "ID=URL")]
    vehicles: Vec<String>,
    /// Read every mission back after the upload and compare it item by item.
    #[arg(long)]
    verify: bool,
    /// Send even when a pre-takeoff check fails (endurance, turns, the vehicle's position and
    /// limits). The failures are printed and the table marks every such vehicle.
    #[arg(long)]
    no_checks: bool,
    /// How far from its mission's take-off a vehicle may stand, in metres.
    #[arg(long, default_value_t = 500.0, value_name = "M")]
    home_tolerance_m: f64,
    #[command(flatten)]
    airframe: AirframeArgs,
    #[command(flatten)]
    link: LinkArgs,
}

struct Target {
    /// Where the vehicle was given, for messages: `FLEET.toml: vehicle 2` or `--vehicle ID=URL`.
    from: String,
    id: String,
    url: String,
    sysid: Option<u8>,
}

fn targets(args: &Args) -> anyhow::Result<Vec<Target>> {
    let mut out = Vec::new();
    if let Some(path) = &args.fleet {
        let text = formats::flight_files::read_text(path)?;
        let vehicles = fleet::parse(&text).map_err(|e| anyhow!("{}", e.in_file(path)))?;
        out.extend(vehicles.into_iter().enumerate().map(|(i, v)| Target {
            from: format!("{}: vehicle {}", path.display(), i + 1),
            id: v.id,
            url: v.connect,
            sysid: Some(v.sysid),
        }));
    }
    for spec in &args.vehicles {
        let (id, url) = spec
            .split_once('=')
            .ok_or_else(|| anyhow!("--vehicle `{spec}`: expected ID=URL"))?;
        fleet::check_endpoint(url).map_err(|e| anyhow!("--vehicle `{spec}`: {e}"))?;
        if out.iter().any(|t| t.id == id) {
            return Err(anyhow!(
                "--vehicle `{spec}`: vehicle `{id}` is already listed"
            ));
        }
        out.push(Target {
            from: format!("--vehicle `{spec}`"),
            id: id.to_owned(),
            url: url.to_owned(),
            sysid: None,
        });
    }
    if out.is_empty() {
        return Err(anyhow!(
            "no vehicles: give --fleet FLEET.toml or --vehicle ID=URL"
        ));
    }
    Ok(out)
}

pub(super) fn mission(
    dir: &Path,
    id: &str,
) -> anyhow::Result<Vec<mavlink::dialects::common::MISSION_ITEM_INT_DATA>> {
    let path = dir.join(format!("{}.waypoints", file_stem(id)));
    let text = formats::flight_files::read_text(&path).map_err(|e| {
        anyhow!(
            "{e} (plan.json lists sortie `{id}`; write the plan again with `sortie plan` or `sortie export`)"
        )
    })?;
    let items = wpl::parse(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    if items.is_empty() {
        return Err(anyhow!("{}: the mission has no items", path.display()));
    }
    Ok(items)
}

/// The plan of DIR, which says what may be sent.
pub(super) fn manifest(dir: &Path) -> anyhow::Result<Plan> {
    let path = dir.join("plan.json");
    if !path.is_file() {
        return Err(anyhow!(
            "{}: no plan.json: upload sends the sorties of a plan written by `sortie plan` (check a lone mission with `sortie validate FILE`)",
            dir.display()
        ));
    }
    Ok(formats::read_plan(&path)?)
}

/// The fleet's vehicles, each matched to a sortie of the plan; a vehicle for anything else is
/// refused. Returns the sorties no vehicle is given too.
fn match_fleet<'p>(
    plan: &'p Plan,
    dir: &Path,
    targets: &[Target],
) -> anyhow::Result<(Vec<&'p sortie::plan::Sortie>, Vec<String>)> {
    let mut matched = Vec::new();
    for t in targets {
        match plan.sorties.iter().find(|s| s.id == t.id) {
            Some(s) => matched.push(s),
            None => {
                let ids: Vec<&str> = plan.sorties.iter().map(|s| s.id.as_str()).collect();
                return Err(anyhow!(
                    "{} (`{}`): {} has no sortie `{}` (its sorties: {})",
                    t.from,
                    t.id,
                    dir.join("plan.json").display(),
                    t.id,
                    ids.join(", ")
                ));
            }
        }
    }
    let left: Vec<String> = plan
        .sorties
        .iter()
        .filter(|s| !targets.iter().any(|t| t.id == s.id))
        .map(|s| s.id.clone())
        .collect();
    Ok((matched, left))
}

/// Progress on stderr: bars on a terminal, one line per stage change otherwise.
fn progress(ids: &[String]) -> (Events, Option<MultiProgress>) {
    let width = ids.iter().map(|s| s.len()).max().unwrap_or(8);
    if std::io::stderr().is_terminal() {
        let multi = MultiProgress::new();
        let style = ProgressStyle::with_template("{prefix} {bar:30} {pos:>5}/{len:5} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        let bars: Vec<ProgressBar> = ids
            .iter()
            .map(|id| {
                let b = multi.add(ProgressBar::new(1));
                b.set_style(style.clone());
                b.set_prefix(format!("{id:width$}"));
                b.set_message("connecting");
                b
            })
            .collect();
        let events: Events = Arc::new(move |i, e| {
            let b = &bars[i];
            match e {
                Event::Stage(s) => b.set_message(stage(s)),
                Event::Progress(_, p) => {
                    b.set_length(p.total as u64);
                    b.set_position(p.done as u64);
                }
                Event::Finished(Ok(m)) => b.finish_with_message(m),
                Event::Finished(Err(m)) => b.abandon_with_message(format!("FAILED: {m}")),
            }
        });
        (events, Some(multi))
    } else {
        let ids = ids.to_vec();
        let events: Events = Arc::new(move |i, e| {
            let id = &ids[i];
            match e {
                Event::Stage(s) => eprintln!("{id:width$}  {}", stage(s)),
                Event::Progress(..) => {}
                Event::Finished(Ok(m)) => eprintln!("{id:width$}  {m}"),
                Event::Finished(Err(m)) => eprintln!("{id:width$}  FAILED: {m}"),
            }
        });
        (events, None)
    }
}

fn stage(s: Stage) -> &'static str {
    match s {
        Stage::Connecting => "waiting for heartbeat",
        Stage::Checking => "asking the vehicle where it is and what it can fly",
        Stage::Uploading => "uploading",
        Stage::Verifying => "verifying (reading back)",
    }
}

/// The jobs of a plan directory, and the sorties failing their checks (sent only with
/// `--no-checks`).
fn plan_jobs(args: &Args, targets: Vec<Target>) -> Result<(Vec<Job>, Vec<String>), Failure> {
    if args.airframe.describes_airframe() {
        return Err(Failure::input(anyhow!(
            "{}: a plan directory's plan.json says which airframe flies what; --scenario, --airframe and the airframe flags are for one mission file",
            args.dir.display()
        )));
    }
    let plan = manifest(&args.dir).map_err(Failure::input)?;
    let (sorties, left) = match_fleet(&plan, &args.dir, &targets).map_err(Failure::input)?;
    for id in &left {
        eprintln!("warning: sortie `{id}` of the plan has no vehicle in the fleet: it is not sent");
    }
    let mut missions = Vec::with_capacity(targets.len());
    for s in &sorties {
        missions.push((
            s.id.clone(),
            mission(&args.dir, &s.id).map_err(Failure::input)?,
        ));
    }
    // The checks of `sortie validate`, on the files as they are now.
    let report = endurance::check_plan(&plan, &missions, &FlightOptions::default());
    let failing = refuse_failing(args, &report)?;
    let mut jobs = Vec::with_capacity(targets.len());
    for ((t, s), (_, mission)) in targets.into_iter().zip(&sorties).zip(missions) {
        let turn_radius = plan
            .scenario
            .airframes
            .iter()
            .find(|a| a.name == s.airframe_type)
            .map(|a| a.turn_radius);
        jobs.push(Job {
            id: t.id,
            url: t.url,
            sysid: t.sysid,
            mission,
            turn_radius,
        });
    }
    Ok((jobs, failing))
}

/// One mission file for one vehicle, checked against the airframe the flags describe.
fn lone_job(args: &Args, mut targets: Vec<Target>) -> Result<(Vec<Job>, Vec<String>), Failure> {
    let file = &args.dir;
    if targets.len() != 1 {
        return Err(Failure::input(anyhow!(
            "{}: one mission goes to one vehicle; give one --vehicle ID=URL (or a fleet file of one), not {}",
            file.display(),
            targets.len()
        )));
    }
    let items = read_mission(file)?;
    if items.is_empty() {
        return Err(Failure::input(anyhow!(
            "{}: the mission has no items",
            file.display()
        )));
    }
    let t = targets.remove(0);
    let (turn_radius, failing) = if args.airframe.describes_airframe() {
        let (limits, reserve_fraction, strict) = args.airframe.limits(file)?;
        let opts = CheckOptions {
            reserve_fraction,
            strict,
            climb_angle_deg: FlightOptions::default().climb_angle_deg,
        };
        let check = endurance::check_mission(&t.id, "-", &limits, &items, &opts);
        let report = Report {
            missions: vec![check],
            reserve_fraction,
        };
        (Some(limits.turn_radius), refuse_failing(args, &report)?)
    } else if args.no_checks {
        eprintln!(
            "warning: --no-checks: {} is sent without endurance and turn checks (no airframe given)",
            file.display()
        );
        (None, Vec::new())
    } else {
        return Err(Failure::input(anyhow!(
            "{}: which airframe flies this mission? It is checked before it is sent: pass --scenario SCENARIO.toml --airframe TYPE, or the airframe's figures (--speed-kmh, --endurance-h, --turn-radius-m), or --no-checks",
            file.display()
        )));
    };
    let job = Job {
        id: t.id,
        url: t.url,
        sysid: t.sysid,
        mission: items,
        turn_radius,
    };
    Ok((vec![job], failing))
}

/// The sorties failing `report`'s checks: an error (nothing sent) unless `--no-checks`.
fn refuse_failing(args: &Args, report: &Report) -> Result<Vec<String>, Failure> {
    let failing: Vec<String> = report.failures().map(|m| m.sortie.clone()).collect();
    for w in report.warnings() {
        eprintln!("warning: {w}");
    }
    if report.passes() {
        return Ok(failing);
    }
    let table = report.table(false);
    if args.no_checks {
        eprintln!(
            "warning: --no-checks: sending missions that fail their pre-takeoff checks:\n{table}"
        );
        Ok(failing)
    } else {
        Err(Failure::work(anyhow!(
            "{} of {} missions fail their pre-takeoff checks; nothing was sent:\n{table}",
            failing.len(),
            report.missions.len()
        )))
    }
}

pub fn run(args: Args) -> Outcome {
    let targets = targets(&args).map_err(Failure::input)?;
    let mut opts = args.link.options(args.verify).map_err(Failure::input)?;
    sortie::limits::EARTH_DISTANCE_M
        .check(args.home_tolerance_m, "it")
        .map_err(|m| Failure::input(anyhow!("--home-tolerance-m {m}")))?;
    opts.checks = Checks {
        enforce: !args.no_checks,
        home_tolerance: Metres(args.home_tolerance_m),
    };
    let (jobs, failing) = if args.dir.is_file() {
        lone_job(&args, targets)?
    } else {
        plan_jobs(&args, targets)?
    };
    if args.no_checks {
        eprintln!(
            "warning: --no-checks: the vehicles' position and limits are checked but do not stop an upload"
        );
    }
    let ids: Vec<String> = jobs.iter().map(|j| j.id.clone()).collect();
    let (events, multi) = progress(&ids);
    let rt = runtime().map_err(Failure::work)?;
    let outcomes = rt.block_on(upload_all(jobs, opts, events));
    drop(multi);

    let width = ids.iter().map(|s| s.len()).max().unwrap_or(7).max(7);
    println!(
        "{:width$}  {:>5}  {:9}  {:9}  {:6}  {:>5}  {:>7}  {:>7}  result",
        "vehicle", "sysid", "autopilot", "transfer", "checks", "items", "retries", "seconds"
    );
    let mut failed = Vec::new();
    for o in &outcomes {
        let sysid = o.sysid.map_or("-".to_owned(), |s| s.to_string());
        let autopilot = o.autopilot.map_or("-".to_owned(), |a| a.name());
        let mut checks = if args.no_checks { "OFF" } else { "pass" }.to_owned();
        if failing.contains(&o.id) {
            checks = "FAILED".into();
        }
        let (carried, result) = match &o.result {
            Ok(s) => (s.carried.describe(), sortie::link::fleet::describe(s)),
            Err(e) => {
                if e.stage == Stage::Checking {
                    checks = "FAILED".into();
                }
                failed.push(format!("{}: {e}", o.id));
                ("-".to_owned(), format!("FAILED: {e}"))
            }
        };
        println!(
            "{:width$}  {sysid:>5}  {autopilot:9}  {carried:9}  {checks:6}  {:>5}  {:>7}  {:>7.2}  {result}",
            o.id, o.items, o.retries, o.seconds
        );
        if let Ok(s) = &o.result {
            for w in &s.warnings {
                println!("{:width$}  warning: {w}", "");
            }
            if let Some(h) = &s.home {
                println!("{:width$}  note: {h}", "");
            }
            if let Some(v) = &s.verified {
                for note in &v.notes {
                    println!("{:width$}  note: {note}", "");
                }
            }
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Failure::work(anyhow!(
            "{} of {} vehicles failed:\n  {}",
            failed.len(),
            outcomes.len(),
            failed.join("\n  ")
        )))
    }
}
