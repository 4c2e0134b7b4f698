//! `sortie watch DIR --fleet FLEET.toml [--start-at UTC] [--time-scale K] [--json]`: the fleet
//! against its plan, once a second, without commanding anything: mode, armed, current item,
//! distance to the next, ahead or behind the plan's timeline, relay-to-served distance against
//! the relay range, time since the last heartbeat, and alerts. Ends when every vehicle has
//! flown and landed, or on Ctrl-C.

use super::fleet_view::{self, Alerts, Clock};
use super::fly::{drive, scale};
use super::link_args::LinkArgs;
use super::{Failure, Outcome, utc};
use anyhow::anyhow;
use sortie::link::flying::Sortie;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The plan's output directory (`sortie plan --out DIR`).
    dir: PathBuf,
    /// The fleet file (TOML).
    #[arg(long, value_name = "FLEET.toml")]
    fleet: PathBuf,
    /// Plan hour 0 in UTC (as `sortie fly` was given it): now, now+SECONDS,
    /// YYYY-MM-DDTHH:MM[:SS]Z or HH:MM[:SS].
    #[arg(long, default_value = "now", value_name = "UTC")]
    start_at: String,
    /// Plan hours per wall-clock hour.
    #[arg(long, default_value_t = 1.0, value_name = "K")]
    time_scale: f64,
    /// One JSON line per vehicle per second on stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// Alert when a vehicle is later than its plan by more than this, in plan minutes.
    #[arg(long, default_value_t = 5.0, value_name = "MIN")]
    behind_min: f64,
    /// Alert when a vehicle's heartbeat has not come for this long, in seconds.
    #[arg(long, default_value_t = 5.0, value_name = "S")]
    silent_s: f64,
    /// Where the flight logs go (default DIR/flown).
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    #[command(flatten)]
    link: LinkArgs,
}

pub fn run(args: Args) -> Outcome {
    let k = scale(args.time_scale)?;
    let start = utc::parse_start(&args.start_at, utc::now_unix())
        .map_err(|e| Failure::input(anyhow!("--start-at {e}")))?;
    let fleet = fleet_view::load(&args.dir, &args.fleet)?;
    let opts = args.link.options(false).map_err(Failure::input)?;
    let clock = Clock {
        start_unix: start,
        scale: k,
    };
    let sorties = fleet
        .entries
        .iter()
        .map(|e| Sortie {
            id: e.id.clone(),
            url: e.url.clone(),
            sysid: Some(e.sysid),
            mission: e.mission.clone(),
            turn_radius: e.turn_radius,
            takeoff_at: None,
        })
        .collect();
    let alerts = Alerts {
        behind_min: args.behind_min,
        silent_s: args.silent_s,
    };
    let statuses = drive(&fleet, sorties, opts, &clock, &alerts, args.json)?;
    let log_dir = args
        .log_dir
        .clone()
        .unwrap_or_else(|| args.dir.join("flown"));
    eprint!(
        "{}",
        fleet_view::finish(&fleet, &statuses, &clock, &log_dir)?
    );
    Ok(())
}
