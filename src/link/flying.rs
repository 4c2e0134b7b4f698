//! Flying the fleet: one task per vehicle (as [`super::fleet`] uploads), each finding its
//! vehicle, running the pre-takeoff checks, reading the mission back to be sure the vehicle
//! holds the one verified, waiting for its take-off time, reading it back once more, then
//! arming it and starting the mission (each a command by the command protocol), and watching
//! it until it has landed. Without a take-off time a task only watches.
//!
//! What every task knows is on a shared [`Board`] (phase and telemetry per vehicle), which the
//! caller reads to draw the fleet; a vehicle that refuses or fails ends its own task only.

use super::command::Command;
use super::conn::{Found, Link};
use super::fleet::{Options, download_from, pre_takeoff};
use super::telemetry::Telemetry;
use super::{Autopilot, LinkError, verify};
use crate::units::Metres;
use mavlink::MavHeader;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavMessage};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How often a watching task looks at the stop flag.
const POLL: Duration = Duration::from_millis(200);

/// The read-back before take-off starts this much (wall time) ahead of it.
pub const READBACK_LEAD: Duration = Duration::from_secs(2);

#[derive(Debug, Clone)]
pub struct Sortie {
    pub id: String,
    pub url: String,
    pub sysid: Option<u8>,
    /// The mission as its `.waypoints` file holds it (item 0 the home).
    pub mission: Vec<MISSION_ITEM_INT_DATA>,
    pub turn_radius: Option<Metres>,
    /// When to arm and start it; `None` only watches.
    pub takeoff_at: Option<Instant>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Phase {
    Connecting,
    Checking,
    Verifying,
    Waiting,
    Arming,
    Starting,
    Flying,
    Watching,
    Landed,
    /// The vehicle refused to arm or start: the autopilot's reason.
    Refused(String),
    /// Anything else that stopped it: the step and why.
    Failed(String),
}

impl Phase {
    pub fn name(&self) -> &'static str {
        match self {
            Phase::Connecting => "connecting",
            Phase::Checking => "checking",
            Phase::Verifying => "reading back",
            Phase::Waiting => "waiting",
            Phase::Arming => "arming",
            Phase::Starting => "starting",
            Phase::Flying => "flying",
            Phase::Watching => "watching",
            Phase::Landed => "landed",
            Phase::Refused(_) => "REFUSED",
            Phase::Failed(_) => "FAILED",
        }
    }

    /// The task is over.
    pub fn ended(&self) -> bool {
        matches!(self, Phase::Landed | Phase::Refused(_) | Phase::Failed(_))
    }

    pub fn reason(&self) -> Option<&str> {
        match self {
            Phase::Refused(r) | Phase::Failed(r) => Some(r),
            _ => None,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Status {
    pub phase: Phase,
    pub sysid: Option<u8>,
    pub autopilot: Option<Autopilot>,
    pub telemetry: Telemetry,
    /// When MISSION_START was accepted.
    pub started_at: Option<Instant>,
    /// MISSION_CURRENT's total the verified mission gives (without ArduPilot's home).
    pub expected_total: Option<u16>,
    /// Warnings of the pre-takeoff checks.
    pub warnings: Vec<String>,
}

pub type Board = Arc<Mutex<Vec<Status>>>;

pub fn board(sorties: &[Sortie]) -> Board {
    Arc::new(Mutex::new(
        sorties
            .iter()
            .map(|s| Status {
                phase: Phase::Connecting,
                sysid: s.sysid,
                autopilot: None,
                telemetry: Telemetry::new(s.sysid.unwrap_or(0)),
                started_at: None,
                expected_total: None,
                warnings: Vec::new(),
            })
            .collect(),
    ))
}

fn with<R>(board: &Board, i: usize, f: impl FnOnce(&mut Status) -> R) -> R {
    let mut b = board.lock().unwrap_or_else(|e| e.into_inner());
    f(&mut b[i])
}

/// Fly (or watch) every sortie at once; returns when every task has ended or `stop` is set.
pub async fn fly_all(sorties: Vec<Sortie>, opts: Options, board: Board, stop: Arc<AtomicBool>) {
    let opts = Arc::new(opts);
    let mut handles = Vec::new();
    for (i, s) in sorties.into_iter().enumerate() {
        let (opts, board, stop) = (Arc::clone(&opts), Arc::clone(&board), Arc::clone(&stop));
        handles.push(tokio::spawn(async move {
            if let Err(phase) = one(i, &s, &opts, &board, &stop).await {
                with(&board, i, |st| st.phase = phase);
            }
        }));
    }
    for h in handles {
        if let Err(e) = h.await {
            std::panic::resume_unwind(e.into_panic());
        }
    }
}

fn failed(step: &str) -> impl Fn(LinkError) -> Phase + '_ {
    move |e| Phase::Failed(format!("{step}: {e}"))
}

async fn one(
    i: usize,
    s: &Sortie,
    opts: &Options,
    board: &Board,
    stop: &AtomicBool,
) -> Result<(), Phase> {
    let mut link = Link::open(&s.url, opts.key.as_ref())
        .await
        .map_err(failed("connect"))?;
    let found = link
        .find_vehicle(s.sysid, opts.heartbeat_wait)
        .await
        .map_err(failed("connect"))?;
    with(board, i, |st| {
        st.sysid = Some(found.peer.system);
        st.autopilot = Some(found.autopilot);
        st.telemetry = Telemetry::new(found.peer.system);
        // Known before any heartbeat of the task's own: the items' numbering depends on it.
        st.telemetry.autopilot = Some(found.autopilot);
    });
    let Some(takeoff_at) = s.takeoff_at else {
        with(board, i, |st| st.phase = Phase::Watching);
        return watch(&mut link, i, board, stop, None, true).await;
    };
    with(board, i, |st| st.phase = Phase::Checking);
    let checked = pre_takeoff(&mut link, found, &s.mission, s.turn_radius, opts)
        .await
        .map_err(failed("pre-takeoff check"))?;
    with(board, i, |st| {
        st.warnings = checked.warnings;
        st.phase = Phase::Verifying;
    });
    let total = holds_mission(&mut link, found, &s.mission, opts)
        .await
        .map_err(failed("the vehicle does not hold the verified mission (upload it with `sortie upload --verify`)"))?;
    with(board, i, |st| {
        st.expected_total = Some(total);
        st.phase = Phase::Waiting;
    });
    watch(
        &mut link,
        i,
        board,
        stop,
        Some(takeoff_at.checked_sub(READBACK_LEAD).unwrap_or(takeoff_at)),
        false,
    )
    .await?;
    with(board, i, |st| st.phase = Phase::Verifying);
    holds_mission(&mut link, found, &s.mission, opts)
        .await
        .map_err(failed(
            "read-back before take-off: the mission changed on the vehicle",
        ))?;
    with(board, i, |st| st.phase = Phase::Waiting);
    watch(&mut link, i, board, stop, Some(takeoff_at), false).await?;
    if stop.load(Ordering::Relaxed) {
        return Err(Phase::Failed("stopped before take-off".into()));
    }
    with(board, i, |st| st.phase = Phase::Arming);
    // What the vehicle reports while a command waits for its answer is telemetry too: a start
    // whose COMMAND_ACK is lost waits a timeout, and the mission's first items go by meanwhile.
    let mut seen = |h: &MavHeader, m: &MavMessage| {
        with(board, i, |st| st.telemetry.on_message(Instant::now(), h, m));
    };
    let (r, _) = link
        .run_seeing(
            Command::arm(found.peer, true, opts.timing),
            &mut |_| {},
            &mut seen,
        )
        .await;
    r.map_err(refusal)?;
    with(board, i, |st| {
        st.telemetry.armed_by_command(Instant::now());
        st.phase = Phase::Starting;
    });
    let (r, _) = link
        .run_seeing(
            Command::mission_start(found.peer, opts.timing, found.autopilot),
            &mut |_| {},
            &mut seen,
        )
        .await;
    if let Err(e) = r {
        // Not left armed on the ground.
        let _ = link
            .run(Command::arm(found.peer, false, opts.timing), &mut |_| {})
            .await;
        return Err(refusal(e));
    }
    with(board, i, |st| {
        st.started_at = Some(Instant::now());
        st.phase = Phase::Flying;
    });
    watch(&mut link, i, board, stop, None, true).await
}

fn refusal(e: LinkError) -> Phase {
    match e {
        LinkError::CommandRefused { .. } => Phase::Refused(e.to_string()),
        other => Phase::Failed(other.to_string()),
    }
}

/// Read the mission back and compare it with `mission` as the vehicle keeps it; the total its
/// MISSION_CURRENT should then report.
async fn holds_mission(
    link: &mut Link,
    found: Found,
    mission: &[MISSION_ITEM_INT_DATA],
    opts: &Options,
) -> Result<u16, LinkError> {
    let sent = found.autopilot.mission_for(mission);
    let (r, _) = download_from(link, found, opts, &mut |_| {}).await;
    let (got, _) = r?;
    verify::compare(&sent, &got, found.autopilot)?;
    let home = usize::from(found.autopilot.replaces_home());
    Ok(u16::try_from(sent.len().saturating_sub(home)).unwrap_or(u16::MAX))
}

/// Feed the vehicle's messages to its telemetry until `until` (or, with `until_landed`, until it
/// has landed), or until told to stop.
async fn watch(
    link: &mut Link,
    i: usize,
    board: &Board,
    stop: &AtomicBool,
    until: Option<Instant>,
    until_landed: bool,
) -> Result<(), Phase> {
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        let now = Instant::now();
        if until.is_some_and(|u| now >= u) {
            return Ok(());
        }
        let wake = until.map_or(now + POLL, |u| u.min(now + POLL));
        let got = link
            .next_message(tokio::time::Instant::from_std(wake))
            .await
            .map_err(failed("link"))?;
        if let Some((h, msg)) = got {
            let landed = with(board, i, |st| {
                st.telemetry.on_message(Instant::now(), &h, &msg);
                st.telemetry.landed()
            });
            if until_landed && landed {
                with(board, i, |st| st.phase = Phase::Landed);
                return Ok(());
            }
        }
    }
}
