//! The whole fleet at once: one tokio task and one connection per vehicle, each finding its
//! vehicle by heartbeat, uploading, and (if asked) reading the mission back to compare.
//! Progress goes to a callback (the CLI draws it); results come back in the order given.
//!
//! Each vehicle is talked to with the strategy its autopilot takes ([`Strategy`]): pipelined
//! for ArduPilot, the spec's one-at-a-time for everything else. A pipelined transfer that
//! finds the vehicle does not take it ([`LinkError::NotPipelined`]) goes again as the spec has
//! it, unless pipelining was asked for by name.

use super::autopilot::{Autopilot, Limit, Strategy};
use super::conn::{Found, Link};
use super::probe::{Facts, Probe, Source};
use super::signing::SigningKey;
use super::upload::{Pace, Upload, UploadReport};
use super::verify::{self, VerifyReport};
use super::{LinkError, Progress, Timing, pipelined, spec};
use crate::flight::vehicle::{self, VehicleFacts};
use crate::units::{LatLon, Metres};
use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use std::sync::Arc;
use std::time::Duration;
use tokio::time::Instant;

/// One vehicle's upload.
#[derive(Debug, Clone)]
pub struct Job {
    /// The name shown to the user (a sortie or airframe id).
    pub id: String,
    /// Our side of the link, as a `mavlink` crate connection string.
    pub url: String,
    /// The vehicle's system id; `None` takes the first vehicle heard.
    pub sysid: Option<u8>,
    pub mission: Vec<MISSION_ITEM_INT_DATA>,
    /// The radius the mission's arcs were drawn at (the airframe's turn radius), for the check
    /// against the vehicle's bank limit.
    pub turn_radius: Option<Metres>,
}

/// The pre-takeoff checks against what the vehicle reports ([`crate::flight::vehicle`]).
#[derive(Debug, Clone, Copy)]
pub struct Checks {
    /// Refuse to send on a failed check; when false (`--no-checks`) the failures are warnings.
    pub enforce: bool,
    /// How far from the mission's take-off the vehicle may stand.
    pub home_tolerance: Metres,
}

impl Default for Checks {
    fn default() -> Self {
        Checks {
            enforce: true,
            home_tolerance: Metres(500.0),
        }
    }
}

#[derive(Debug, Clone)]
pub struct Options {
    pub timing: Timing,
    pub verify: bool,
    pub key: Option<SigningKey>,
    /// How long to wait for the first heartbeat.
    pub heartbeat_wait: Duration,
    pub strategy: Strategy,
    pub checks: Checks,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            timing: Timing::default(),
            verify: false,
            key: None,
            heartbeat_wait: Duration::from_secs(10),
            strategy: Strategy::Auto,
            checks: Checks::default(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Connecting,
    Checking,
    Uploading,
    Verifying,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Connecting => "connect",
            Stage::Checking => "pre-takeoff check",
            Stage::Uploading => "upload",
            Stage::Verifying => "verify",
        }
    }
}

#[derive(Debug, Clone)]
pub enum Event {
    Stage(Stage),
    Progress(Stage, Progress),
    Finished(Result<String, String>),
}

pub type Events = Arc<dyn Fn(usize, Event) + Send + Sync>;

/// How a transfer was carried: the strategy, and why it changed if it did.
#[derive(Debug, Clone, PartialEq)]
pub struct Carried {
    pub strategy: Strategy,
    /// Set when a pipelined transfer found the vehicle does not take it and went again as the
    /// spec has it.
    pub fell_back: Option<String>,
}

impl Carried {
    pub fn describe(&self) -> String {
        match &self.fell_back {
            None => self.strategy.name().to_owned(),
            Some(_) => format!("{} (after pipelined)", self.strategy.name()),
        }
    }
}

#[derive(Debug)]
pub struct Summary {
    pub autopilot: Autopilot,
    pub upload: UploadReport,
    pub carried: Carried,
    pub verified: Option<VerifyReport>,
    /// What the vehicle reported before the upload.
    pub facts: VehicleFacts,
    /// Checks that failed but did not stop the upload (`--no-checks`).
    pub warnings: Vec<String>,
    /// What the vehicle does with item 0 (the home).
    pub home: Option<String>,
}

/// A vehicle that failed: the step, the cause, and whether the vehicle had already accepted the
/// upload (a read-back that failed after it did leaves the new mission on the vehicle).
#[derive(Debug)]
pub struct Failed {
    pub stage: Stage,
    pub error: LinkError,
    pub accepted: Option<UploadReport>,
}

impl Failed {
    /// A failure before the vehicle accepted anything.
    fn at(stage: Stage, error: LinkError) -> Self {
        Failed {
            stage,
            error,
            accepted: None,
        }
    }
}

impl std::fmt::Display for Failed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.accepted.is_some() {
            write!(
                f,
                "uploaded (accepted by the vehicle), {} failed: {}",
                self.stage.name(),
                self.error
            )
        } else {
            write!(f, "{} failed: {}", self.stage.name(), self.error)
        }
    }
}

#[derive(Debug)]
pub struct Outcome {
    pub id: String,
    pub sysid: Option<u8>,
    pub autopilot: Option<Autopilot>,
    pub items: usize,
    pub result: Result<Summary, Failed>,
    pub retries: u32,
    /// The transfer's time (upload and verify), from the first message of the upload (after
    /// the vehicle's heartbeat and the probe) to the end.
    pub seconds: f64,
}

/// Upload `mission` to a vehicle found on `link`, with the strategy it takes.
pub async fn upload_to(
    link: &mut Link,
    found: Found,
    mission: &[MISSION_ITEM_INT_DATA],
    opts: &Options,
    on_progress: &mut (dyn FnMut(Progress) + Send),
) -> (Result<(UploadReport, Carried), LinkError>, u32) {
    let strategy = found.autopilot.strategy(opts.strategy);
    let pace = Pace::of(strategy, opts.strategy, &opts.timing);
    let up = match Upload::new(found.peer, mission, opts.timing, pace) {
        Ok(up) => up.settled_by_readback().for_autopilot(found.autopilot),
        Err(e) => return (Err(e), 0),
    };
    let (r, n) = link.run(up, on_progress).await;
    let r = r.map(|u| {
        let carried = match &u.fell_back {
            Some(why) => carried(Strategy::Spec, Some(why.clone())),
            None => carried(strategy, None),
        };
        (u, carried)
    });
    (r, n)
}

/// Read the mission of a vehicle found on `link`, with the strategy it takes.
pub async fn download_from(
    link: &mut Link,
    found: Found,
    opts: &Options,
    on_progress: &mut (dyn FnMut(Progress) + Send),
) -> (
    Result<(Vec<MISSION_ITEM_INT_DATA>, Carried), LinkError>,
    u32,
) {
    let strategy = found.autopilot.strategy(opts.strategy);
    let spec = spec::download::Download::new(found.peer, found.autopilot, opts.timing);
    if strategy == Strategy::Spec {
        let (r, n) = link.run(spec, on_progress).await;
        return (r.map(|d| (d, carried(Strategy::Spec, None))), n);
    }
    let (r, n) = link
        .run(
            pipelined::download::Download::new(found.peer, found.autopilot, opts.timing),
            on_progress,
        )
        .await;
    match r {
        Err(LinkError::NotPipelined(why)) if opts.strategy == Strategy::Auto => {
            tracing::info!(
                system = found.peer.system,
                "download goes again as the spec has it: {why}"
            );
            let (r, m) = link.run(spec, on_progress).await;
            (r.map(|d| (d, carried(Strategy::Spec, Some(why)))), n + m)
        }
        r => (r.map(|d| (d, carried(Strategy::Pipelined, None))), n),
    }
}

fn carried(strategy: Strategy, fell_back: Option<String>) -> Carried {
    Carried {
        strategy,
        fell_back,
    }
}

struct Attempt {
    sysid: Option<u8>,
    autopilot: Option<Autopilot>,
    retries: u32,
    began: Option<Instant>,
}

async fn upload_one(
    index: usize,
    job: &Job,
    opts: &Options,
    events: &Events,
    at: &mut Attempt,
) -> Result<Summary, Failed> {
    events(index, Event::Stage(Stage::Connecting));
    let mut link = Link::open(&job.url, opts.key.as_ref())
        .await
        .map_err(|e| Failed::at(Stage::Connecting, e))?;
    let found = link
        .find_vehicle(job.sysid, opts.heartbeat_wait)
        .await
        .map_err(|e| Failed::at(Stage::Connecting, e))?;
    at.sysid = Some(found.peer.system);
    at.autopilot = Some(found.autopilot);
    events(index, Event::Stage(Stage::Checking));
    let Checked {
        reported,
        facts,
        warnings,
    } = pre_takeoff(&mut link, found, &job.mission, job.turn_radius, opts)
        .await
        .map_err(|e| Failed::at(Stage::Checking, e))?;
    let home_note = if !found.autopilot.replaces_home() {
        Some(format!(
            "item 0 (home) not sent: {} takes item 0 as the first to fly; the vehicle uses its own home",
            found.autopilot.name()
        ))
    } else if let (Some(home), Some((at, _, what))) = (job.mission.first(), facts.position) {
        let base = LatLon::new(f64::from(home.x) / 1e7, f64::from(home.y) / 1e7);
        Some(format!(
            "item 0 (home): ArduPilot keeps its own home there; its {what} is {:.0} m from the mission's take-off",
            vehicle::ground_distance(base, at).0
        ))
    } else {
        None
    };
    // The transfers start from the round trips the probe measured.
    let opts = &Options {
        timing: Timing {
            measured_rtt: reported.round_trip,
            ..opts.timing
        },
        ..opts.clone()
    };
    let mission = found.autopilot.mission_for(&job.mission);
    at.began = Some(Instant::now());
    let (upload, carried, settled) =
        upload_settled(index, &mut link, found, &mission, opts, events, at).await?;
    let verified = if settled.is_some() {
        settled
    } else if opts.verify {
        events(index, Event::Stage(Stage::Verifying));
        let mut on_down = |p| events(index, Event::Progress(Stage::Verifying, p));
        let (r, n) = download_from(&mut link, found, opts, &mut on_down).await;
        at.retries += n;
        let checked = r.and_then(|(got, _)| verify::compare(&mission, &got, found.autopilot));
        match checked {
            Ok(v) => Some(v),
            Err(error) => {
                return Err(Failed {
                    stage: Stage::Verifying,
                    error,
                    accepted: Some(upload),
                });
            }
        }
    } else {
        None
    };
    Ok(Summary {
        autopilot: found.autopilot,
        upload,
        carried,
        verified,
        facts,
        warnings,
        home: home_note,
    })
}

/// What the pre-takeoff checks found on a vehicle that passed them (or, with the checks not
/// enforced, failed them: the failures are its warnings).
pub struct Checked {
    pub reported: Facts,
    pub facts: VehicleFacts,
    pub warnings: Vec<String>,
}

/// The pre-takeoff checks against what the vehicle reports: where it stands and what it can fly
/// (`link::probe`, `flight::vehicle`). A refusal is [`LinkError::Refused`] naming every failed
/// check, unless the options say the checks are warnings.
pub async fn pre_takeoff(
    link: &mut Link,
    found: Found,
    mission: &[MISSION_ITEM_INT_DATA],
    turn_radius: Option<Metres>,
    opts: &Options,
) -> Result<Checked, LinkError> {
    // Not counted in the retries: a parameter a firmware does not have is asked for three
    // times by design (ArduPlane's old and new names are both tried).
    let (r, _) = link
        .run(
            Probe::new(found.peer, found.autopilot, opts.timing),
            &mut |_| {},
        )
        .await;
    let reported = r?;
    let facts = vehicle_facts(&reported);
    let findings = vehicle::check(mission, &facts, opts.checks.home_tolerance, turn_radius);
    let refusals: Vec<String> = findings
        .iter()
        .filter(|f| f.refuse)
        .map(|f| f.text.clone())
        .collect();
    if !refusals.is_empty() && opts.checks.enforce {
        return Err(LinkError::Refused(refusals.join("; ")));
    }
    if !reported.unanswered.is_empty() {
        tracing::debug!(
            system = found.peer.system,
            "parameters not answered: {:?}",
            reported.unanswered
        );
    }
    Ok(Checked {
        reported,
        facts,
        warnings: findings.into_iter().map(|f| f.text).collect(),
    })
}

/// Upload, and when the vehicle had every item but its final ACK never came, read back what
/// it holds: the mission, and the upload is done (that read-back is its verify); anything
/// else, and it goes again, as many times in all as the timing's retries allow.
async fn upload_settled(
    index: usize,
    link: &mut Link,
    found: Found,
    mission: &[MISSION_ITEM_INT_DATA],
    opts: &Options,
    events: &Events,
    at: &mut Attempt,
) -> Result<(UploadReport, Carried, Option<VerifyReport>), Failed> {
    // Uploads started again after a read-back that did not hold the mission.
    let mut restarted = 0;
    loop {
        events(index, Event::Stage(Stage::Uploading));
        let mut on_up = |p| events(index, Event::Progress(Stage::Uploading, p));
        let (r, n) = upload_to(link, found, mission, opts, &mut on_up).await;
        at.retries += n;
        let (mut upload, carried) = r.map_err(|e| Failed::at(Stage::Uploading, e))?;
        upload.restarts += restarted;
        if !upload.unconfirmed {
            return Ok((upload, carried, None));
        }
        events(index, Event::Stage(Stage::Verifying));
        let mut on_down = |p| events(index, Event::Progress(Stage::Verifying, p));
        let (r, n) = download_from(link, found, opts, &mut on_down).await;
        at.retries += n;
        match r.and_then(|(got, _)| verify::compare(mission, &got, found.autopilot)) {
            Ok(v) => return Ok((upload, carried, Some(v))),
            Err(e) if upload.restarts >= opts.timing.retries => {
                let e = LinkError::Timeout {
                    step: format!(
                        "the vehicle took every item but never acknowledged the upload, {} uploads in a row, and the last read-back failed: {e}",
                        upload.restarts + 1
                    ),
                    retries: at.retries,
                };
                return Err(Failed::at(Stage::Uploading, e));
            }
            Err(e) => {
                tracing::info!(
                    system = found.peer.system,
                    "the read-back after an unacknowledged upload does not hold the mission ({e}): uploading again"
                );
                restarted = upload.restarts + 1;
            }
        }
    }
}

/// The probe's answers as the pre-takeoff checks take them.
pub fn vehicle_facts(f: &Facts) -> VehicleFacts {
    let limit = |l| f.limit(l).map(|(name, v)| (name.to_owned(), v));
    VehicleFacts {
        position: f.position.map(|(p, source)| {
            let what = match source {
                Source::Home => "home",
                Source::Position => "position",
            };
            (LatLon::new(p.lat_deg, p.lon_deg), Metres(p.alt_m), what)
        }),
        airspeed_max: limit(Limit::AirspeedMax),
        airspeed_cruise: limit(Limit::AirspeedCruise),
        bank_max: limit(Limit::BankMax),
    }
}

/// Upload every job concurrently; one outcome per job, in the same order.
pub async fn upload_all(jobs: Vec<Job>, opts: Options, events: Events) -> Vec<Outcome> {
    let opts = Arc::new(opts);
    let mut handles = Vec::with_capacity(jobs.len());
    for (index, job) in jobs.into_iter().enumerate() {
        let opts = Arc::clone(&opts);
        let events = Arc::clone(&events);
        handles.push(tokio::spawn(async move {
            let mut at = Attempt {
                sysid: job.sysid,
                autopilot: None,
                retries: 0,
                began: None,
            };
            let result = upload_one(index, &job, &opts, &events, &mut at).await;
            let finished = match &result {
                Ok(s) => Ok(describe(s)),
                Err(e) => Err(e.to_string()),
            };
            events(index, Event::Finished(finished));
            Outcome {
                id: job.id,
                sysid: at.sysid,
                autopilot: at.autopilot,
                items: job.mission.len(),
                result,
                retries: at.retries,
                seconds: at.began.map_or(0.0, |t| t.elapsed().as_secs_f64()),
            }
        }));
    }
    let mut outcomes = Vec::with_capacity(handles.len());
    for h in handles {
        match h.await {
            Ok(o) => outcomes.push(o),
            // A task only fails to join if it panicked, which is a bug: re-raise it.
            Err(e) => std::panic::resume_unwind(e.into_panic()),
        }
    }
    outcomes
}

/// One line for a successful upload.
pub fn describe(s: &Summary) -> String {
    let mut line = match &s.verified {
        None => "uploaded".to_owned(),
        Some(v) if v.notes.is_empty() => "uploaded, verified".to_owned(),
        Some(v) => format!("uploaded, verified ({} notes)", v.notes.len()),
    };
    for at in &s.upload.reboots {
        line.push_str(&format!(
            "; vehicle rebooted at item {at}; upload restarted"
        ));
    }
    if s.upload.unconfirmed {
        line.push_str("; final ACK lost, the read-back shows the vehicle holds the mission");
    }
    let other = (s.upload.restarts as usize).saturating_sub(s.upload.reboots.len());
    if other > 0 {
        line.push_str(&format!(
            "; restarted {other}x (final ACK lost or upload dropped by the vehicle)"
        ));
    }
    if let Some(why) = &s.carried.fell_back {
        line.push_str(&format!("; pipelined upload not taken ({why})"));
    }
    line
}

/// What a download read, the requests it had to repeat, and how long it took from the first
/// request (not counting the wait for the vehicle's heartbeat).
pub struct Downloaded {
    /// The mission with its home in item 0, as a `.waypoints` file holds it.
    pub items: Vec<MISSION_ITEM_INT_DATA>,
    pub autopilot: Autopilot,
    pub carried: Carried,
    pub retries: u32,
    pub seconds: f64,
    /// Where item 0 came from, when the vehicle does not keep a home item of its own.
    pub home_note: Option<String>,
}

/// A home item (item 0 of a `.waypoints` file) at a reported position.
fn home_item(at: Option<(LatLon, Metres, &'static str)>) -> MISSION_ITEM_INT_DATA {
    let (ll, alt) = at.map_or((LatLon::new(0.0, 0.0), Metres(0.0)), |(ll, alt, _)| {
        (ll, alt)
    });
    MISSION_ITEM_INT_DATA {
        seq: 0,
        frame: mavlink::dialects::common::MavFrame::MAV_FRAME_GLOBAL,
        command: mavlink::dialects::common::MavCmd::MAV_CMD_NAV_WAYPOINT,
        current: 1,
        autocontinue: 1,
        x: (ll.lat_deg * 1e7).round() as i32,
        y: (ll.lon_deg * 1e7).round() as i32,
        z: alt.0 as f32,
        mission_type: mavlink::dialects::common::MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    }
}

/// Read the mission of the vehicle on `url`. A vehicle that keeps no home item (all but
/// ArduPilot) gets its reported home put in item 0, as QGroundControl does on a download.
pub async fn download(
    url: &str,
    sysid: Option<u8>,
    opts: &Options,
    on_progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<Downloaded, LinkError> {
    let mut link = Link::open(url, opts.key.as_ref()).await?;
    let found = link.find_vehicle(sysid, opts.heartbeat_wait).await?;
    let started = std::time::Instant::now();
    let home = if found.autopilot.replaces_home() {
        None
    } else {
        let (r, _) = link
            .run(
                Probe::new(found.peer, found.autopilot, opts.timing),
                &mut |_| {},
            )
            .await;
        Some(vehicle_facts(&r?).position)
    };
    let (r, retries) = download_from(&mut link, found, opts, on_progress).await;
    let (mut items, carried) = r?;
    let home_note = home.map(|at| {
        items.insert(0, home_item(at));
        for (i, it) in items.iter_mut().enumerate() {
            it.seq = i as u16;
        }
        match at {
            Some((ll, alt, what)) => format!(
                "item 0 is the vehicle's reported {what} {:.7}, {:.7}, {:.1} m ({} keeps no home item)",
                ll.lat_deg,
                ll.lon_deg,
                alt.0,
                found.autopilot.name()
            ),
            None => format!(
                "item 0 is a placeholder at 0, 0: {} keeps no home item and did not report its home",
                found.autopilot.name()
            ),
        }
    });
    Ok(Downloaded {
        items,
        autopilot: found.autopilot,
        carried,
        retries,
        seconds: started.elapsed().as_secs_f64(),
        home_note,
    })
}

/// Clear the mission of the vehicle on `url`.
pub async fn clear(url: &str, sysid: Option<u8>, opts: &Options) -> Result<u32, LinkError> {
    let mut link = Link::open(url, opts.key.as_ref()).await?;
    let found = link.find_vehicle(sysid, opts.heartbeat_wait).await?;
    let (r, n) = link
        .run(
            super::clear::Clear::new(found.peer, opts.timing),
            &mut |_| {},
        )
        .await;
    r.map(|()| n)
}
