//! `sortie watch DIR --fleet FLEET.toml [--start-at UTC] [--time-scale K] [--json]`: the fleet
//! against its plan, once a second, without commanding anything: mode, armed, current item,
//! distance to the next, ahead or behind the plan's timeline, relay-to-served distance against
//! the relay range, time since the last heartbeat, and alerts. Ends when every vehicle has
//! flown and landed, or on Ctrl-C.

use super::fleet_view::{self, Alerts, Clock, Fleet};
use super::fly::drive;
use super::link_args::LinkArgs;
use super::{Failure, Outcome, utc};
use anyhow::anyhow;
use sortie::link::flying::Sortie;
use std::path::PathBuf;

/// What `watch` takes, and `fly` too (it watches the fleet it started).
#[derive(clap::Args)]
pub struct Args {
    /// The plan's output directory (`sortie plan --out DIR`).
    pub dir: PathBuf,
    /// The fleet file (TOML): which vehicle flies which sortie, and where it is.
    #[arg(long, value_name = "FLEET.toml")]
    pub fleet: PathBuf,
    /// Plan hour 0 in UTC: now, now+SECONDS, YYYY-MM-DDTHH:MM[:SS]Z, or HH:MM[:SS] (the next);
    /// for `watch`, as `sortie fly` was given it.
    #[arg(long, default_value = "now", value_name = "UTC")]
    pub start_at: String,
    /// Plan hours per wall-clock hour (simulated vehicles flying at the same scale).
    #[arg(long, default_value_t = 1.0, value_name = "K")]
    pub time_scale: f64,
    /// One JSON line per vehicle per second on stdout instead of the table (while flying).
    #[arg(long)]
    pub json: bool,
    /// Alert when a vehicle is later than its plan by more than this, in plan minutes.
    #[arg(long, default_value_t = 5.0, value_name = "MIN")]
    pub behind_min: f64,
    /// Alert when a vehicle's heartbeat has not come for this long, in seconds.
    #[arg(long, default_value_t = 5.0, value_name = "S")]
    pub silent_s: f64,
    /// Where the flight logs go (default DIR/flown).
    #[arg(long, value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    #[command(flatten)]
    pub link: LinkArgs,
}

impl Args {
    /// Plan hour 0 and the time scale, checked.
    pub fn clock(&self) -> Result<Clock, Failure> {
        let k = self.time_scale;
        if !(k.is_finite() && k > 0.0 && k <= 100_000.0) {
            return Err(Failure::input(anyhow!(
                "--time-scale {}: it must be above 0 and at most 100000",
                sortie::limits::show(k)
            )));
        }
        use sortie::limits::{PLAN_MINUTES, SILENT_S};
        if !PLAN_MINUTES.contains(self.behind_min) {
            return Err(Failure::input(anyhow!(
                "--behind-min {}",
                PLAN_MINUTES.refusal(self.behind_min, "it")
            )));
        }
        if !SILENT_S.contains(self.silent_s) {
            return Err(Failure::input(anyhow!(
                "--silent-s {}",
                SILENT_S.refusal(self.silent_s, "it")
            )));
        }
        let start = utc::parse_start(&self.start_at, utc::now_unix())
            .map_err(|e| Failure::input(anyhow!("--start-at {e}")))?;
        Ok(Clock {
            start_unix: start,
            scale: k,
        })
    }

    pub fn alerts(&self) -> Alerts {
        Alerts {
            behind_min: self.behind_min,
            silent_s: self.silent_s,
        }
    }

    pub fn log_dir(&self) -> PathBuf {
        self.log_dir
            .clone()
            .unwrap_or_else(|| self.dir.join("flown"))
    }
}

/// The fleet's vehicles to drive, each started at `takeoff_at` of its entry (or, with `None`,
/// left to fly as something else started it).
pub fn sorties(
    fleet: &Fleet,
    takeoff_at: impl Fn(&fleet_view::Entry) -> Option<std::time::Instant>,
) -> Vec<Sortie> {
    fleet
        .entries
        .iter()
        .map(|e| Sortie {
            id: e.id.clone(),
            url: e.url.clone(),
            sysid: Some(e.sysid),
            mission: e.mission.clone(),
            turn_radius: e.turn_radius,
            takeoff_at: takeoff_at(e),
        })
        .collect()
}

pub fn run(args: Args) -> Outcome {
    let clock = args.clock()?;
    let fleet = fleet_view::load(&args.dir, &args.fleet)?;
    let opts = args.link.options(false).map_err(Failure::input)?;
    let sorties = sorties(&fleet, |_| None);
    let statuses = drive(&fleet, sorties, opts, &clock, &args.alerts(), args.json)?;
    eprint!(
        "{}",
        fleet_view::finish(&fleet, &statuses, &clock, &args.log_dir())?
    );
    Ok(())
}
