//! What `fly` and `watch` share: the plan and the fleet file read together, the plan's clock
//! (plan hours against UTC, scaled), the schedule, the fleet's rows against the plan once a
//! second (a table, or one JSON line per vehicle), and at the end each vehicle's flight log and
//! a summary against the plan.

use super::Failure;
use super::upload::{manifest, mission};
use super::utc;
use anyhow::anyhow;
use serde_json::json;
use sortie::flight::progress::Timeline;
use sortie::flight::vehicle::ground_distance;
use sortie::formats::{self, fleet, flight_files::file_stem};
use sortie::link::flying::{Phase, Status};
use sortie::plan::{Plan, Sortie};
use sortie::scenario::Role;
use sortie::units::{Hours, Km, LatLon, Metres};
use std::path::Path;
use std::time::Instant;

pub struct Entry {
    pub id: String,
    pub url: String,
    pub sysid: u8,
    pub sortie: Sortie,
    pub mission: Vec<mavlink::dialects::common::MISSION_ITEM_INT_DATA>,
    pub timeline: Timeline,
    pub relay_range: Option<Km>,
    pub turn_radius: Option<Metres>,
    /// Plan hours the operator holds the take-off back by (`--delay`).
    pub delay_h: f64,
}

impl Entry {
    pub fn home(&self) -> Option<LatLon> {
        self.mission
            .first()
            .map(|h| LatLon::new(f64::from(h.x) / 1e7, f64::from(h.y) / 1e7))
    }

    /// When it is armed and started, in plan hours.
    pub fn takeoff_h(&self) -> f64 {
        self.sortie.takeoff_h.0 + self.delay_h
    }
}

pub struct Fleet {
    pub plan: Plan,
    pub entries: Vec<Entry>,
    /// Sorties of the plan no vehicle is given.
    pub left: Vec<String>,
}

/// DIR's plan and the fleet file, every vehicle matched to a sortie of the plan.
pub fn load(dir: &Path, fleet_path: &Path) -> Result<Fleet, Failure> {
    let plan = manifest(dir).map_err(Failure::input)?;
    let text = formats::flight_files::read_text(fleet_path).map_err(Failure::input)?;
    let vehicles = fleet::parse(&text)
        .map_err(|e| Failure::input(anyhow!("{}: {e}", fleet_path.display())))?;
    let mut entries = Vec::new();
    for (i, v) in vehicles.into_iter().enumerate() {
        let Some(s) = plan.sorties.iter().find(|s| s.id == v.id) else {
            let ids: Vec<&str> = plan.sorties.iter().map(|s| s.id.as_str()).collect();
            return Err(Failure::input(anyhow!(
                "{}: vehicle {} (`{}`): {} has no sortie `{}` (its sorties: {})",
                fleet_path.display(),
                i + 1,
                v.id,
                dir.join("plan.json").display(),
                v.id,
                ids.join(", ")
            )));
        };
        let items = mission(dir, &s.id).map_err(Failure::input)?;
        let af = plan
            .scenario
            .airframes
            .iter()
            .find(|a| a.name == s.airframe_type);
        let cruise = af.map_or(20.0, |a| a.speed.to_metres_per_second());
        entries.push(Entry {
            id: v.id,
            url: v.connect,
            sysid: v.sysid,
            timeline: Timeline::of(&items, s.takeoff_h, cruise),
            sortie: s.clone(),
            mission: items,
            relay_range: af.and_then(|a| a.relay_range),
            turn_radius: af.map(|a| a.turn_radius),
            delay_h: 0.0,
        });
    }
    let left = plan
        .sorties
        .iter()
        .filter(|s| !entries.iter().any(|e| e.id == s.id))
        .map(|s| s.id.clone())
        .collect();
    Ok(Fleet {
        plan,
        entries,
        left,
    })
}

/// Plan hour 0 at `start_unix`, plan time running `scale` times faster than the wall clock.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    pub start_unix: f64,
    pub scale: f64,
}

impl Clock {
    pub fn plan_h(&self, unix: f64) -> f64 {
        (unix - self.start_unix) * self.scale / 3600.0
    }

    pub fn unix_at(&self, plan_h: f64) -> f64 {
        self.start_unix + plan_h * 3600.0 / self.scale
    }

    pub fn now_h(&self) -> f64 {
        self.plan_h(utc::now_unix())
    }

    /// The monotonic instant of plan hour `h` (now, if it has passed).
    pub fn instant_at(&self, plan_h: f64) -> Instant {
        let ahead = self.unix_at(plan_h) - utc::now_unix();
        Instant::now() + std::time::Duration::from_secs_f64(ahead.clamp(0.0, 1e9))
    }

    /// The plan hour of a monotonic instant.
    pub fn plan_h_of(&self, at: Instant) -> f64 {
        self.plan_h(utc::now_unix() - at.elapsed().as_secs_f64())
    }
}

fn role(r: Role) -> &'static str {
    match r {
        Role::Recon => "recon",
        Role::Relay => "relay",
    }
}

/// The schedule: every vehicle's take-off and landing, in plan hours and UTC.
pub fn schedule(fleet: &Fleet, clock: &Clock) -> String {
    let w = fleet
        .entries
        .iter()
        .map(|e| e.id.len())
        .max()
        .unwrap_or(7)
        .max(7);
    let mut out = format!(
        "plan hour 0 = {} UTC, {}x\n{:w$}  {:5}  {:>5}  {:>9}  {:19}  {:>9}  {:>9}  covers\n",
        utc::format(clock.start_unix),
        clock.scale,
        "vehicle",
        "role",
        "sysid",
        "take-off",
        "take-off (UTC)",
        "landing",
        "length"
    );
    let mut order: Vec<&Entry> = fleet.entries.iter().collect();
    order.sort_by(|a, b| a.takeoff_h().total_cmp(&b.takeoff_h()));
    for e in order {
        let covers: Vec<String> = e
            .sortie
            .covers
            .iter()
            .map(|c| format!("{} {:.2}-{:.2} h", c.sortie, c.from_h.0, c.to_h.0))
            .collect();
        let delay = if e.delay_h > 0.0 {
            format!(" (held back {:.0} min)", e.delay_h * 60.0)
        } else {
            String::new()
        };
        out.push_str(&format!(
            "{:w$}  {:5}  {:>5}  {:>7.2} h  {:19}  {:>7.2} h  {:>6.0} km  {}{delay}\n",
            e.id,
            role(e.sortie.role),
            e.sysid,
            e.takeoff_h(),
            utc::format(clock.unix_at(e.takeoff_h())),
            e.sortie.landing_h.0 + e.delay_h,
            e.timeline.length.0,
            if covers.is_empty() {
                "-".to_owned()
            } else {
                covers.join(", ")
            },
        ));
    }
    if let Some(r) = &fleet.plan.relays {
        for d in &r.delays {
            out.push_str(&format!(
                "note: the plan holds {} back by {:.1} h so that fewer relays serve\n",
                d.sortie, d.by_h.0
            ));
        }
    }
    for id in &fleet.left {
        out.push_str(&format!(
            "note: sortie {id} has no vehicle in the fleet file: it does not fly\n"
        ));
    }
    out
}

/// Alert thresholds.
#[derive(Debug, Clone, Copy)]
pub struct Alerts {
    pub behind_min: f64,
    pub silent_s: f64,
}

/// One vehicle at one moment, against the plan.
pub struct Row {
    pub json: serde_json::Value,
    pub line: String,
    /// The line's columns, as [`COLUMNS`] names them.
    pub cells: Vec<String>,
    pub alerts: Vec<String>,
}

/// The items each vehicle started that earlier rows did not report.
#[derive(Default)]
pub struct Seen {
    items: Vec<usize>,
    phases: Vec<String>,
}

impl Seen {
    /// Phase changes since the last call, as lines for the operator.
    pub fn changes(&mut self, fleet: &Fleet, st: &[Status]) -> Vec<String> {
        self.phases.resize(st.len(), String::new());
        let mut out = Vec::new();
        for (i, s) in st.iter().enumerate() {
            let now = match s.phase.reason() {
                Some(r) => format!("{}: {r}", s.phase.name()),
                None => s.phase.name().to_owned(),
            };
            if self.phases[i] != now {
                out.push(format!("{}  {now}", fleet.entries[i].id));
                self.phases[i] = now;
            }
        }
        out
    }
}

fn position_or_home(e: &Entry, s: &Status) -> Option<LatLon> {
    s.telemetry.position.map(|p| p.0).or_else(|| e.home())
}

pub fn rows(
    fleet: &Fleet,
    st: &[Status],
    clock: &Clock,
    alerts: &Alerts,
    seen: &mut Seen,
) -> Vec<Row> {
    let now_h = clock.now_h();
    seen.items.resize(st.len(), 0);
    let mut out = Vec::with_capacity(st.len());
    for (i, (e, s)) in fleet.entries.iter().zip(st).enumerate() {
        let t = &s.telemetry;
        let mut warn = Vec::new();
        let flying = matches!(s.phase, Phase::Flying | Phase::Watching) && t.armed;
        let behind = if flying {
            t.current
                .and_then(|c| {
                    e.timeline
                        .expected(c, t.position.map(|p| p.0), Hours(now_h))
                })
                .map(|x| (now_h - x.0) * 60.0)
        } else if matches!(
            s.phase,
            Phase::Connecting
                | Phase::Checking
                | Phase::Verifying
                | Phase::Waiting
                | Phase::Arming
                | Phase::Starting
        ) && now_h > e.sortie.takeoff_h.0
        {
            Some((now_h - e.sortie.takeoff_h.0) * 60.0)
        } else {
            None
        };
        if let Some(b) = behind.filter(|b| *b > alerts.behind_min) {
            warn.push(format!("behind schedule by {b:.1} min"));
        }
        let dist_next = match (t.current, t.position) {
            (Some(c), Some((at, _))) if flying => e.timeline.distance_to(c, at),
            _ => None,
        };
        let hb_age = t.last_heartbeat.map(|h| h.elapsed().as_secs_f64());
        if let Some(a) = hb_age.filter(|a| *a > alerts.silent_s && !s.phase.ended()) {
            warn.push(format!("link silent for {a:.0} s"));
        }
        if let (Some(want), Some(got)) = (s.expected_total, t.total)
            && want != got
        {
            warn.push(format!(
                "mission changed on the vehicle: it reports {got} items, {want} were verified"
            ));
        }
        let relay = e
            .sortie
            .covers
            .iter()
            .find(|c| c.from_h.0 <= now_h && now_h <= c.to_h.0)
            .map(|c| {
                let served = fleet.entries.iter().position(|x| x.id == c.sortie);
                let d = served.and_then(|j| {
                    let a = position_or_home(e, s)?;
                    let b = position_or_home(&fleet.entries[j], &st[j])?;
                    Some(ground_distance(a, b).0 / 1000.0)
                });
                let range = e.relay_range.map(|r| r.0);
                if let (Some(d), Some(r)) = (d, range)
                    && d > r
                {
                    warn.push(format!(
                        "relay out of range: {d:.1} km from {} (range {r:.0} km)",
                        c.sortie
                    ));
                }
                (c.sortie.clone(), d, range)
            });
        if let Some(r) = s.phase.reason() {
            warn.push(format!("{}: {r}", s.phase.name()));
        }
        let new: Vec<u16> = t
            .items
            .iter()
            .skip(seen.items[i])
            .map(|(q, _)| *q)
            .collect();
        seen.items[i] = t.items.len();
        let mode = if t.autopilot.is_some() {
            t.mode()
        } else {
            "-".to_owned()
        };
        let json = json!({
            "t_h": now_h,
            "unix": utc::now_unix(),
            "vehicle": e.id,
            "role": role(e.sortie.role),
            "phase": s.phase.name(),
            "reason": s.phase.reason(),
            "mode": mode,
            "armed": t.armed,
            "item": t.current,
            "total": t.total,
            "started": new,
            "dist_next_km": dist_next.map(|d| d.0),
            "behind_min": behind,
            "relay": relay.as_ref().map(|(served, d, r)| json!({"serves": served, "distance_km": d, "range_km": r})),
            "heartbeat_age_s": hb_age,
            "alerts": warn,
        });
        let fmt = |v: Option<f64>, p: usize| v.map_or("-".to_owned(), |v| format!("{v:.p$}"));
        let item = match (t.current, t.total) {
            (Some(c), Some(n)) => format!("{c}/{n}"),
            (Some(c), None) => format!("{c}"),
            _ => "-".to_owned(),
        };
        let relay_s = relay.as_ref().map_or("-".to_owned(), |(served, d, r)| {
            format!("{} {}/{} km", served, fmt(*d, 1), fmt(*r, 0))
        });
        let cells = vec![
            e.id.clone(),
            role(e.sortie.role).to_owned(),
            s.phase.name().to_owned(),
            mode,
            if t.armed { "ARMED" } else { "-" }.to_owned(),
            item,
            fmt(dist_next.map(|d| d.0), 1),
            fmt(behind, 1),
            relay_s,
            fmt(hb_age, 1),
            warn.join("; "),
        ];
        let line = columns(&cells);
        out.push(Row {
            json,
            line,
            cells,
            alerts: warn,
        });
    }
    out
}

/// The columns of a row.
pub const COLUMNS: [&str; 11] = [
    "vehicle",
    "role",
    "phase",
    "mode",
    "armed",
    "item",
    "next km",
    "late min",
    "relay to served / range",
    "hb s",
    "alerts",
];

fn columns<S: AsRef<str>>(c: &[S]) -> String {
    let c: Vec<&str> = c.iter().map(AsRef::as_ref).collect();
    format!(
        "{:14} {:5} {:12} {:7} {:5} {:>9} {:>8} {:>8} {:26} {:>5}  {}",
        c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10]
    )
}

pub fn header() -> String {
    columns(&COLUMNS)
}

/// The flight log of each vehicle (`<dir>/<id>.csv`: every item it started, planned against
/// flown), the summary against the plan (`<dir>/summary.json`), and the summary as a table.
pub fn finish(
    fleet: &Fleet,
    st: &[Status],
    clock: &Clock,
    log_dir: &Path,
) -> Result<String, Failure> {
    std::fs::create_dir_all(log_dir)
        .map_err(|e| Failure::work(anyhow!("{}: {e}", log_dir.display())))?;
    // Exposure flown is measured as the plan's: in the scenario's plane, against its radars.
    let frame = fleet.plan.scenario.frame();
    let radars: Vec<_> = fleet
        .plan
        .scenario
        .groups
        .iter()
        .map(|g| g.radar.clone())
        .collect();
    let mut table = format!(
        "{:14} {:5} {:>17} {:>17} {:>19} {:>21} {:>9}  result\n",
        "vehicle",
        "role",
        "take-off plan/flown h",
        "landing plan/flown h",
        "length plan/flown km",
        "exposure plan/flown min",
        "items"
    );
    let mut summary = Vec::new();
    for (e, s) in fleet.entries.iter().zip(st) {
        let t = &s.telemetry;
        let mut csv = String::from("seq,command,planned_h,flown_h,late_min\n");
        for (seq, at) in &t.items {
            let flown = clock.plan_h_of(*at);
            let (cmd, planned) = match e.timeline.item(*seq) {
                Some(p) => (
                    format!("{:?}", p.command),
                    Some(e.sortie.takeoff_h.0 + p.start_s / 3600.0),
                ),
                None => ("?".to_owned(), None),
            };
            let cmd = cmd.strip_prefix("MAV_CMD_").unwrap_or(&cmd).to_owned();
            csv.push_str(&format!(
                "{seq},{cmd},{},{flown:.4},{}\n",
                planned.map_or(String::new(), |p| format!("{p:.4}")),
                planned.map_or(String::new(), |p| format!("{:.2}", (flown - p) * 60.0))
            ));
        }
        let path = log_dir.join(format!("{}.csv", file_stem(&e.id)));
        std::fs::write(&path, csv)
            .map_err(|err| Failure::work(anyhow!("{}: {err}", path.display())))?;
        let f = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.2}"));
        let result = match s.phase.reason() {
            Some(r) => format!("{}: {r}", s.phase.name()),
            None => s.phase.name().to_owned(),
        };
        // The first item the vehicle reported started, else the start's COMMAND_ACK: after a
        // lost ACK that comes a timeout (and K times as much plan time) after the take-off.
        let takeoff = t
            .items
            .first()
            .map(|(_, at)| *at)
            .or(s.started_at)
            .map(|a| clock.plan_h_of(a));
        let landing = t.disarmed_at.map(|a| clock.plan_h_of(a));
        let length_km = t.armed_at.map(|_| t.flown_m / 1000.0);
        let exposure_h = sortie::flight::flown::exposure(&t.track, &frame, &radars).map(|h| h.0);
        table.push_str(&format!(
            "{:14} {:5} {:>8} / {:>6} {:>8} / {:>6} {:>9.0} / {:>7} {:>10.1} / {:>8} {:>4}/{:<4}  {result}\n",
            e.id,
            role(e.sortie.role),
            format!("{:.2}", e.sortie.takeoff_h.0),
            f(takeoff),
            format!("{:.2}", e.sortie.landing_h.0),
            f(landing),
            e.timeline.length.0,
            length_km.map_or("-".to_owned(), |k| format!("{k:.0}")),
            e.sortie.exposure_h.0 * 60.0,
            exposure_h.map_or("-".to_owned(), |h| format!("{:.1}", h * 60.0)),
            t.items.len(),
            e.timeline.items.len(),
        ));
        summary.push(json!({
            "vehicle": e.id,
            "role": role(e.sortie.role),
            "result": s.phase.name(),
            "reason": s.phase.reason(),
            "held_back_h": e.delay_h,
            "takeoff_h": {"planned": e.sortie.takeoff_h.0, "flown": takeoff},
            "landing_h": {"planned": e.sortie.landing_h.0, "flown": landing},
            "length_km": {"planned": e.timeline.length.0, "flown": length_km},
            "exposure_h": {"planned": e.sortie.exposure_h.0, "flown": exposure_h},
            "items": {"planned": e.timeline.items.len(), "flown": t.items.len()},
            "track_points": t.track.len(),
        }));
    }
    let path = log_dir.join("summary.json");
    let text = serde_json::to_string_pretty(&summary)
        .map_err(|err| Failure::work(anyhow!("{}: {err}", path.display())))?;
    std::fs::write(&path, text + "\n")
        .map_err(|err| Failure::work(anyhow!("{}: {err}", path.display())))?;
    table.push_str(&format!(
        "flight logs (every item started, planned against flown) and summary.json: {}\n",
        log_dir.display()
    ));
    Ok(table)
}
