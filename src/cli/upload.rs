//! `sortie upload DIR --fleet FLEET.toml [--verify]`: fly each vehicle's mission
//! (`DIR/<id>.waypoints`) onto it, all vehicles at once, and print a table of the results.

use super::link_args::{LinkArgs, runtime};
use super::{Failure, Outcome};
use anyhow::anyhow;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use sortie::formats::{fleet, wpl};
use sortie::link::fleet::{Event, Events, Job, Stage, upload_all};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(clap::Args)]
pub struct Args {
    /// The plan's output directory, holding `<id>.waypoints` per vehicle.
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
    #[command(flatten)]
    link: LinkArgs,
}

struct Target {
    id: String,
    url: String,
    sysid: Option<u8>,
}

fn targets(args: &Args) -> anyhow::Result<Vec<Target>> {
    let mut out = Vec::new();
    if let Some(path) = &args.fleet {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        let vehicles = fleet::parse(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        out.extend(vehicles.into_iter().map(|v| Target {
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

fn mission(
    dir: &Path,
    id: &str,
) -> anyhow::Result<Vec<mavlink::dialects::common::MISSION_ITEM_INT_DATA>> {
    let path = dir.join(format!("{id}.waypoints"));
    let text = std::fs::read_to_string(&path).map_err(|e| {
        anyhow!(
            "{}: {e} (is `{id}` a flying sortie of the plan in {}?)",
            path.display(),
            dir.display()
        )
    })?;
    let items = wpl::parse(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    if items.is_empty() {
        return Err(anyhow!("{}: the mission has no items", path.display()));
    }
    Ok(items)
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
        Stage::Uploading => "uploading",
        Stage::Verifying => "verifying (reading back)",
    }
}

pub fn run(args: Args) -> Outcome {
    let targets = targets(&args).map_err(Failure::input)?;
    let opts = args.link.options(args.verify).map_err(Failure::input)?;
    let mut jobs = Vec::with_capacity(targets.len());
    for t in targets {
        let mission = mission(&args.dir, &t.id).map_err(Failure::input)?;
        jobs.push(Job {
            id: t.id,
            url: t.url,
            sysid: t.sysid,
            mission,
        });
    }
    let ids: Vec<String> = jobs.iter().map(|j| j.id.clone()).collect();
    let (events, multi) = progress(&ids);
    let rt = runtime().map_err(Failure::work)?;
    let outcomes = rt.block_on(upload_all(jobs, opts, events));
    drop(multi);

    let width = ids.iter().map(|s| s.len()).max().unwrap_or(7).max(7);
    println!(
        "{:width$}  {:>5}  {:9}  {:9}  {:>5}  {:>7}  {:>7}  result",
        "vehicle", "sysid", "autopilot", "transfer", "items", "retries", "seconds"
    );
    let mut failed = Vec::new();
    for o in &outcomes {
        let sysid = o.sysid.map_or("-".to_owned(), |s| s.to_string());
        let autopilot = o.autopilot.map_or("-".to_owned(), |a| a.name());
        let (carried, result) = match &o.result {
            Ok(s) => (s.carried.describe(), sortie::link::fleet::describe(s)),
            Err(e) => {
                failed.push(format!("{}: {e}", o.id));
                ("-".to_owned(), format!("FAILED: {e}"))
            }
        };
        println!(
            "{:width$}  {sysid:>5}  {autopilot:9}  {carried:9}  {:>5}  {:>7}  {:>7.2}  {result}",
            o.id, o.items, o.retries, o.seconds
        );
        if let Ok(s) = &o.result
            && let Some(v) = &s.verified
        {
            for note in &v.notes {
                println!("{:width$}  note: {note}", "");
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
