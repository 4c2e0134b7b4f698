//! `sortie fly DIR --fleet FLEET.toml [--start-at UTC|now] [--time-scale K] [--dry-run] [--yes]`:
//! start every vehicle of the fleet at its sortie's planned take-off and watch the fleet to the
//! last landing.
//!
//! The schedule comes first (`--dry-run` stops there). Nothing is armed without `--yes` or a
//! typed `yes` on a terminal. Every mission then passes the checks `sortie validate` runs, and
//! every vehicle the pre-takeoff checks of `sortie upload` (where it stands, what it can fly)
//! and a read-back showing it holds the mission of DIR; a read-back again just before its
//! take-off; then it is armed and its mission started. A vehicle that refuses is named with the
//! autopilot's reason, and the others go on.

use super::fleet_view::{self, Alerts, Clock, Seen};
use super::link_args::runtime;
use super::{Failure, Outcome, tui};
use anyhow::anyhow;
use sortie::flight::FlightOptions;
use sortie::flight::endurance;
use sortie::link::fleet::Checks;
use sortie::link::flying::{self, Phase, Sortie};
use sortie::units::Metres;
use std::io::{BufRead, IsTerminal, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    watch: super::watch::Args,
    /// Print the schedule and stop.
    #[arg(long)]
    dry_run: bool,
    /// Arm and start without asking.
    #[arg(long)]
    yes: bool,
    /// Hold one vehicle's take-off back by MIN plan minutes: ID=MIN (repeatable).
    #[arg(long = "delay", value_name = "ID=MIN")]
    delays: Vec<String>,
    /// How far from its mission's take-off a vehicle may stand, in metres.
    #[arg(long, default_value_t = 500.0, value_name = "M")]
    home_tolerance_m: f64,
}

pub fn run(args: Args) -> Outcome {
    let w = &args.watch;
    let clock = w.clock()?;
    let mut fleet = fleet_view::load(&w.dir, &w.fleet)?;
    for d in &args.delays {
        let (id, min) = d
            .split_once('=')
            .ok_or_else(|| Failure::input(anyhow!("--delay `{d}`: expected ID=MINUTES")))?;
        let min: f64 = min
            .parse()
            .ok()
            .filter(|m: &f64| sortie::limits::PLAN_MINUTES.contains(*m))
            .ok_or_else(|| {
                Failure::input(anyhow!(
                    "--delay `{d}`: minutes must be a number {}",
                    sortie::limits::PLAN_MINUTES.describe()
                ))
            })?;
        let e = fleet
            .entries
            .iter_mut()
            .find(|e| e.id == id)
            .ok_or_else(|| {
                Failure::input(anyhow!(
                    "--delay `{d}`: no vehicle `{id}` in the fleet file"
                ))
            })?;
        e.delay_h = min / 60.0;
    }
    let mut opts = w.link.options(false).map_err(Failure::input)?;
    sortie::limits::EARTH_DISTANCE_M
        .check(args.home_tolerance_m, "it")
        .map_err(|m| Failure::input(anyhow!("--home-tolerance-m {m}")))?;
    opts.checks = Checks {
        enforce: true,
        home_tolerance: Metres(args.home_tolerance_m),
    };
    // With --json, stdout carries the JSON lines only.
    let schedule = fleet_view::schedule(&fleet, &clock);
    if w.json {
        eprint!("{schedule}");
    } else {
        print!("{schedule}");
    }
    if args.dry_run {
        return Ok(());
    }
    // The checks of `sortie validate`, on the files as they are now: a failing mission flies
    // nowhere.
    let missions: Vec<_> = fleet
        .entries
        .iter()
        .map(|e| (e.id.clone(), e.mission.clone()))
        .collect();
    let report = endurance::check_plan(&fleet.plan, &missions, &FlightOptions::default());
    if !report.passes() {
        return Err(Failure::work(anyhow!(
            "missions fail their pre-takeoff checks; nothing was armed:\n{}",
            report.table(false)
        )));
    }
    confirm(args.yes, fleet.entries.len())?;
    let sorties = super::watch::sorties(&fleet, |e| Some(clock.instant_at(e.takeoff_h())));
    let statuses = drive(&fleet, sorties, opts, &clock, &w.alerts(), w.json)?;
    let table = fleet_view::finish(&fleet, &statuses, &clock, &w.log_dir())?;
    eprint!("{table}");
    let bad: Vec<String> = fleet
        .entries
        .iter()
        .zip(&statuses)
        .filter(|(_, s)| !matches!(s.phase, Phase::Landed))
        .map(|(e, s)| format!("{}: {}", e.id, s.phase.reason().unwrap_or(s.phase.name())))
        .collect();
    if bad.is_empty() {
        Ok(())
    } else {
        Err(Failure::work(anyhow!(
            "{} of {} vehicles did not fly their sortie:\n  {}",
            bad.len(),
            statuses.len(),
            bad.join("\n  ")
        )))
    }
}

fn confirm(yes: bool, n: usize) -> Result<(), Failure> {
    if yes {
        return Ok(());
    }
    if !std::io::stdin().is_terminal() {
        return Err(Failure::input(anyhow!(
            "nothing was armed: standard input is not a terminal; pass --yes to arm and start {n} vehicles on this schedule"
        )));
    }
    eprint!("Arm and start {n} vehicles on this schedule? Type yes: ");
    let _ = std::io::stderr().flush();
    let mut line = String::new();
    std::io::stdin()
        .lock()
        .read_line(&mut line)
        .map_err(|e| Failure::work(anyhow!("reading the answer: {e}")))?;
    if line.trim() == "yes" {
        Ok(())
    } else {
        Err(Failure::work(anyhow!("not confirmed: nothing was armed")))
    }
}

/// Run the vehicles' tasks, drawing the fleet once a second, until every task has ended (or
/// Ctrl-C). The statuses at the end.
pub fn drive(
    fleet: &fleet_view::Fleet,
    sorties: Vec<Sortie>,
    opts: sortie::link::fleet::Options,
    clock: &Clock,
    alerts: &Alerts,
    json: bool,
) -> Result<Vec<flying::Status>, Failure> {
    let rt = runtime().map_err(Failure::work)?;
    let board = flying::board(&sorties);
    let stop = Arc::new(AtomicBool::new(false));
    // The live view on a terminal; plain lines otherwise (a log, a pipe).
    let live = !json && std::io::stdout().is_terminal();
    let mut terminal = live.then(ratatui::init);
    let mut log: Vec<String> = Vec::new();
    rt.block_on(async {
        let tasks = tokio::spawn(flying::fly_all(
            sorties,
            opts,
            Arc::clone(&board),
            Arc::clone(&stop),
        ));
        let mut seen = Seen::default();
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        let mut n = 0u64;
        let ctrl_c = tokio::signal::ctrl_c();
        tokio::pin!(ctrl_c);
        loop {
            tokio::select! {
                _ = tick.tick() => {}
                _ = &mut ctrl_c => {
                    eprintln!("stopping: the vehicles fly on; sortie no longer watches them");
                    stop.store(true, Ordering::Relaxed);
                }
            }
            let snapshot = board.lock().unwrap_or_else(|e| e.into_inner()).clone();
            let changes = seen.changes(fleet, &snapshot);
            let rows = fleet_view::rows(fleet, &snapshot, clock, alerts, &mut seen);
            if let Some(term) = terminal.as_mut() {
                let stamp = format!("plan {:.2} h", clock.now_h());
                log.extend(changes.into_iter().map(|c| format!("{stamp}  {c}")));
                let title = format!("{stamp}, {}x", clock.scale);
                if term.draw(|f| tui::draw(f, &title, &rows, &log)).is_err() || tui::quit_pressed()
                {
                    stop.store(true, Ordering::Relaxed);
                }
            } else {
                for c in changes {
                    eprintln!("{c}");
                }
                if json {
                    for r in &rows {
                        println!("{}", r.json);
                    }
                } else if n.is_multiple_of(10) || rows.iter().any(|r| !r.alerts.is_empty()) {
                    println!("plan {:.2} h\n{}", clock.now_h(), fleet_view::header());
                    for r in &rows {
                        println!("{}", r.line);
                    }
                }
            }
            n += 1;
            if tasks.is_finished() || stop.load(Ordering::Relaxed) {
                break;
            }
        }
        let _ = tasks.await;
    });
    if terminal.take().is_some() {
        ratatui::restore();
        for line in &log {
            eprintln!("{line}");
        }
    }
    let out = board.lock().unwrap_or_else(|e| e.into_inner()).clone();
    Ok(out)
}
