//! Test bench for the transfer machines: an ArduPilot-like vehicle (sans-IO, so the benchmark
//! can also serve it over UDP as a vehicle that is never the bottleneck) and a lossy,
//! duplicating, reordering link in memory, on simulated time. Deterministic per seed.

use super::transfer::{GCS, Peer, Status, Transfer};
use mavlink::MavHeader;
use mavlink::dialects::common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Duration;

pub const VEHICLE: Peer = Peer {
    system: 7,
    component: 1,
};

/// The simulated vehicles store every field as sent (none models an autopilot's storage, see
/// [`super::storage`]): what they hold is compared with what was sent as for a vehicle that
/// keeps everything.
pub const EXACT: super::Autopilot = super::Autopilot::Other(MavAutopilot::MAV_AUTOPILOT_GENERIC);

/// Whose vehicle side the simulated vehicle plays, as their source has it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kind {
    /// ArduPilot's `MissionItemProtocol` (with the options below): any download request in any
    /// order, INVALID_SEQUENCE for a wrong upload seq, a re-request after a second.
    #[default]
    ArduPilot,
    /// PX4's `mavlink_mission.cpp`: a download served strictly in order and aborted (ACK ERROR)
    /// on any other request; busy until a GCS ACK or 5 s after the last item; a wrong upload
    /// seq ignored and the wanted item asked for again every 250 ms; a repeat of the last item
    /// after an upload answered ACCEPTED again.
    Px4,
    /// MAVSDK's `MavlinkMissionTransferServer`: a download cursor that a request for an older
    /// item moves back and a later one leaves (ignored), a transfer given up silently on the
    /// sixth request for one item or after five 0.5 s timeouts; an upload item asked for every
    /// 0.5 s, five times, then given up silently.
    Mavsdk,
}

#[derive(Clone, Default)]
pub struct VehicleOptions {
    pub kind: Kind,
    pub max_items: Option<u16>,
    pub nack: Option<(u16, MavMissionResult)>,
    pub silent_after: Option<u16>,
    pub old_requests: bool,
    /// Answer a wrong seq with INVALID_SEQUENCE only (ArduPilot), not also a new request.
    pub quiet_invalid_sequence: bool,
    /// NACK (MAV_MISSION_ERROR) an item that arrives when no upload is going on.
    pub nack_idle_items: bool,
    /// Answer MISSION_COUNT with NO_SPACE for this long from the start (busy at boot).
    pub busy_for: Duration,
    /// Home (degE7, degE7, mm AMSL), sent on MAV_CMD_REQUEST_MESSAGE for HOME_POSITION.
    pub home: Option<(i32, i32, i32)>,
    /// Parameters answered to PARAM_REQUEST_READ by name; others get no answer.
    pub params: Vec<(&'static str, f32)>,
    /// MISSION_ACK ERRORs sent before the count in answer to the first MISSION_REQUEST_LIST:
    /// ArduPilot's answers to late copies of the items of the upload just before.
    pub stale_errors: usize,
}

impl VehicleOptions {
    /// The vehicle side `kind` as its source has it, ArduPilot's answers included
    /// (INVALID_SEQUENCE and nothing else for a wrong seq, MISSION_REQUEST, ERROR for an item
    /// outside an upload).
    pub fn like(kind: Kind) -> Self {
        VehicleOptions {
            kind,
            quiet_invalid_sequence: true,
            old_requests: kind == Kind::ArduPilot,
            nack_idle_items: true,
            ..Default::default()
        }
    }
}

/// An upload the vehicle receives.
struct Receiving {
    count: u16,
    expected: u16,
    items: Vec<MISSION_ITEM_INT_DATA>,
    /// Requests sent for `expected` (MAVSDK gives up after five).
    requests: u32,
    last_request: Duration,
}

/// A download the vehicle serves (PX4 and MAVSDK keep one; ArduPilot is stateless).
struct Sending {
    /// The next item it expects to be asked for.
    next: u16,
    /// Sends of the current item, and timeouts (MAVSDK counts both against five).
    sends: u32,
    last_activity: Duration,
    /// Whether any item was asked for yet: until then MAVSDK sends its count again on its
    /// timer (`SendOutgoingMission::process_timeout` in `Step::SendCount`).
    asked: bool,
}

pub struct Vehicle {
    pub peer: Peer,
    pub opts: VehicleOptions,
    pub mission: Vec<MISSION_ITEM_INT_DATA>,
    receiving: Option<Receiving>,
    sending: Option<Sending>,
    /// The number of items of the last upload it accepted, while a repeat of its last item may
    /// still be answered ACCEPTED (PX4).
    finished: Option<u16>,
    last_activity: Duration,
    silent: bool,
    pub uploads_completed: u32,
    /// Downloads the vehicle aborted or gave up on.
    pub downloads_aborted: u32,
    /// Who replies go to: the sender of the last message.
    partner: Peer,
    next_heartbeat: Duration,
}

const HEARTBEAT: Duration = Duration::from_millis(1000);

impl Kind {
    /// How long the vehicle waits for an upload item before asking again.
    fn rerequest(self) -> Duration {
        match self {
            Kind::ArduPilot => Duration::from_millis(1000),
            Kind::Px4 => Duration::from_millis(250),
            Kind::Mavsdk => Duration::from_millis(500),
        }
    }

    /// Silence after which a transfer is dropped.
    fn transfer_timeout(self) -> Duration {
        match self {
            Kind::ArduPilot => Duration::from_millis(8000),
            Kind::Px4 => Duration::from_millis(5000),
            Kind::Mavsdk => Duration::from_millis(2500),
        }
    }

    /// What its HEARTBEAT says.
    fn heartbeat_autopilot(self) -> MavAutopilot {
        match self {
            Kind::ArduPilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            Kind::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            Kind::Mavsdk => MavAutopilot::MAV_AUTOPILOT_GENERIC,
        }
    }

    /// The autopilot a ground station takes it for.
    pub fn autopilot(self) -> super::Autopilot {
        super::Autopilot::from_heartbeat(self.heartbeat_autopilot())
    }
}

/// MAVSDK's `retries`: sends of one item (or timeouts) before a transfer is given up.
const MAVSDK_RETRIES: u32 = 5;

impl Vehicle {
    pub fn new(peer: Peer, opts: VehicleOptions) -> Self {
        Vehicle {
            peer,
            opts,
            mission: Vec::new(),
            receiving: None,
            sending: None,
            finished: None,
            last_activity: Duration::ZERO,
            silent: false,
            uploads_completed: 0,
            downloads_aborted: 0,
            partner: GCS,
            next_heartbeat: Duration::ZERO,
        }
    }

    fn kind(&self) -> Kind {
        self.opts.kind
    }

    fn ack(&self, r: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: self.partner.system,
            target_component: self.partner.component,
            mavtype: r,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    #[allow(deprecated)]
    fn request(&self, seq: u16) -> MavMessage {
        let d = MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.partner.system,
            target_component: self.partner.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        };
        if self.opts.old_requests {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq: d.seq,
                target_system: d.target_system,
                target_component: d.target_component,
                mission_type: d.mission_type,
            })
        } else {
            MavMessage::MISSION_REQUEST_INT(d)
        }
    }

    fn item(&self, seq: u16) -> Option<MavMessage> {
        self.mission.get(usize::from(seq)).map(|it| {
            MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                target_system: self.partner.system,
                target_component: self.partner.component,
                ..it.clone()
            })
        })
    }

    /// Ask for the item the upload wants (and count the request).
    fn ask(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if let Some(r) = self.receiving.as_mut() {
            r.requests += 1;
            r.last_request = now;
            let e = r.expected;
            out.push(self.request(e));
        }
    }

    /// A message from `from`; replies are addressed to it.
    pub fn on_message_from(
        &mut self,
        now: Duration,
        from: Peer,
        msg: &MavMessage,
        out: &mut Vec<MavMessage>,
    ) {
        self.partner = from;
        self.on_message(now, msg, out);
    }

    pub fn on_message(&mut self, now: Duration, msg: &MavMessage, out: &mut Vec<MavMessage>) {
        if self.silent {
            return;
        }
        self.last_activity = now;
        #[allow(deprecated)]
        match msg {
            MavMessage::MISSION_COUNT(c) => self.on_count(now, c.count, out),
            MavMessage::MISSION_ITEM_INT(it) => self.on_item(now, it, out),
            MavMessage::MISSION_REQUEST_LIST(_) => self.on_list(now, out),
            MavMessage::MISSION_REQUEST_INT(r) => self.on_request(now, r.seq, out),
            MavMessage::MISSION_REQUEST(r) => self.on_request(now, r.seq, out),
            MavMessage::MISSION_CLEAR_ALL(_) => {
                if self.kind() == Kind::Px4 && self.sending.is_some() {
                    // `handle_mission_clear_all`: busy, a STATUSTEXT and no ACK.
                    return;
                }
                self.mission.clear();
                out.push(self.ack(MavMissionResult::MAV_MISSION_ACCEPTED));
            }
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                let result = if self.opts.home.is_some() && c.param1 == 242.0 {
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    MavResult::MAV_RESULT_UNSUPPORTED
                };
                out.push(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result,
                    target_system: self.partner.system,
                    target_component: self.partner.component,
                    ..Default::default()
                }));
                if let Some((lat, lon, alt)) = self.opts.home {
                    out.push(MavMessage::HOME_POSITION(HOME_POSITION_DATA {
                        latitude: lat,
                        longitude: lon,
                        altitude: alt,
                        ..Default::default()
                    }));
                }
            }
            MavMessage::PARAM_REQUEST_READ(r) => {
                let name = r.param_id.to_str().unwrap_or_default();
                if let Some(&(n, v)) = self.opts.params.iter().find(|(n, _)| *n == name) {
                    out.push(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                        param_value: v,
                        param_count: self.opts.params.len() as u16,
                        param_index: 0,
                        param_id: n.into(),
                        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
                    }));
                }
            }
            MavMessage::MISSION_ACK(a) => {
                // Any GCS ACK ends a download on PX4 and MAVSDK.
                self.sending = None;
                if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED {
                    self.receiving = None;
                }
            }
            _ => {}
        }
    }

    fn on_count(&mut self, now: Duration, count: u16, out: &mut Vec<MavMessage>) {
        if now < self.opts.busy_for {
            return out.push(self.ack(MavMissionResult::MAV_MISSION_NO_SPACE));
        }
        if self.kind() == Kind::Px4 && self.sending.is_some() {
            // `handle_mission_count` outside IDLE and GETLIST: "IGN MISSION_COUNT: Busy".
            return out.push(self.ack(MavMissionResult::MAV_MISSION_ERROR));
        }
        if let Some(r) = &self.receiving {
            match self.kind() {
                // Before item 0 PX4 asks for it again; after, busy and the upload goes on.
                Kind::Px4 if r.expected == 0 => return self.ask(now, out),
                Kind::Px4 => return out.push(self.ack(MavMissionResult::MAV_MISSION_ERROR)),
                // A "busy" callback to the app; nothing is sent.
                Kind::Mavsdk => return,
                Kind::ArduPilot => {}
            }
        }
        if self.opts.max_items.is_some_and(|m| count > m) {
            return out.push(self.ack(MavMissionResult::MAV_MISSION_NO_SPACE));
        }
        self.finished = None;
        if count == 0 {
            self.mission.clear();
            return out.push(self.ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        }
        self.receiving = Some(Receiving {
            count,
            expected: 0,
            items: Vec::new(),
            requests: 0,
            last_request: now,
        });
        self.ask(now, out);
    }

    fn on_item(&mut self, now: Duration, it: &MISSION_ITEM_INT_DATA, out: &mut Vec<MavMessage>) {
        let kind = self.kind();
        let Some(r) = self.receiving.as_mut() else {
            match (kind, self.finished) {
                // `handle_mission_item_both` in IDLE: a repeat of the last item is answered
                // ACCEPTED again, anything else ERROR.
                (Kind::Px4, Some(n)) if it.seq + 1 == n => {
                    out.push(self.ack(MavMissionResult::MAV_MISSION_ACCEPTED))
                }
                (Kind::Px4, _) => out.push(self.ack(MavMissionResult::MAV_MISSION_ERROR)),
                (Kind::ArduPilot, _) if self.opts.nack_idle_items => {
                    out.push(self.ack(MavMissionResult::MAV_MISSION_ERROR))
                }
                _ => {}
            }
            return;
        };
        if it.seq != r.expected {
            if kind != Kind::ArduPilot {
                return;
            }
            out.push(self.ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE));
            if !self.opts.quiet_invalid_sequence {
                self.ask(now, out);
            }
            return;
        }
        if let Some((seq, result)) = self.opts.nack
            && seq == it.seq
        {
            self.receiving = None;
            return out.push(self.ack(result));
        }
        r.items.push(it.clone());
        r.expected += 1;
        r.requests = 0;
        if self.opts.silent_after.is_some_and(|s| it.seq >= s) {
            self.silent = true;
            return;
        }
        if r.expected == r.count {
            let count = r.count;
            self.mission = std::mem::take(&mut r.items);
            self.receiving = None;
            self.finished = Some(count);
            self.uploads_completed += 1;
            return out.push(self.ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        }
        self.ask(now, out);
    }

    fn on_list(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        for _ in 0..std::mem::take(&mut self.opts.stale_errors) {
            out.push(self.ack(MavMissionResult::MAV_MISSION_ERROR));
        }
        if self.kind() == Kind::Mavsdk && self.sending.is_some() {
            // One download at a time: a list request while one is served starts nothing and
            // draws no count (measured on MAVSDK 4.1's MissionRawServer: two list requests
            // back to back, one count, the next 0.5 s later from its own timer).
            return;
        }
        if self.kind() != Kind::ArduPilot {
            self.sending = Some(Sending {
                next: 0,
                sends: 1,
                last_activity: now,
                asked: false,
            });
        }
        out.push(self.count());
        if self.mission.is_empty() {
            self.sending = None;
        }
    }

    fn count(&self) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.mission.len() as u16,
            target_system: self.partner.system,
            target_component: self.partner.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    fn on_request(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        let kind = self.kind();
        if kind == Kind::ArduPilot {
            return out.extend(self.item(seq));
        }
        let Some(s) = self.sending.as_mut() else {
            return;
        };
        s.last_activity = now;
        s.asked = true;
        match kind {
            Kind::Px4 => {
                if seq == s.next && usize::from(seq) < self.mission.len() {
                    s.next += 1;
                } else if seq + 1 != s.next {
                    // "Req. WP was unexpected": abort.
                    self.sending = None;
                    self.downloads_aborted += 1;
                    return out.push(self.ack(MavMissionResult::MAV_MISSION_ERROR));
                }
            }
            Kind::Mavsdk => {
                if seq > s.next {
                    return; // "sequence incorrect"
                }
                if seq < s.next {
                    if s.sends >= MAVSDK_RETRIES {
                        self.sending = None;
                        self.downloads_aborted += 1;
                        return; // "retries exceeded": given up silently
                    }
                } else {
                    s.sends = 0;
                }
                s.sends += 1;
                s.next = seq + 1;
            }
            Kind::ArduPilot => {}
        }
        out.extend(self.item(seq));
    }

    pub fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.silent {
            return;
        }
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + HEARTBEAT;
            out.push(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_FIXED_WING,
                autopilot: self.kind().heartbeat_autopilot(),
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_STANDBY,
                mavlink_version: 3,
            }));
        }
        let kind = self.kind();
        if let Some(s) = self.sending.as_mut() {
            let idle = now - s.last_activity;
            match kind {
                Kind::Mavsdk if idle >= Duration::from_millis(500) => {
                    s.sends += 1;
                    s.last_activity = now;
                    let count_again = !s.asked;
                    if s.sends > MAVSDK_RETRIES {
                        self.sending = None;
                        self.downloads_aborted += 1;
                    } else if count_again {
                        out.push(self.count());
                    }
                }
                Kind::Px4 if idle >= kind.transfer_timeout() => self.sending = None,
                _ => {}
            }
        }
        if let Some(r) = &self.receiving {
            let idle = now - self.last_activity;
            let since_request = now - r.last_request;
            if idle >= kind.transfer_timeout() {
                self.receiving = None;
                if kind == Kind::ArduPilot {
                    out.push(self.ack(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED));
                }
            } else if since_request >= kind.rerequest() {
                if kind == Kind::Mavsdk && r.requests >= MAVSDK_RETRIES {
                    // `ReceiveIncomingMission::process_timeout`: given up, nothing sent.
                    self.receiving = None;
                    return;
                }
                self.ask(now, out);
            }
        }
    }
}

/// Loss, duplication and delay, each direction alike.
#[derive(Clone, Copy)]
pub struct LinkModel {
    pub loss: f64,
    pub duplicate: f64,
    pub latency: Duration,
    /// Extra uniform delay up to this, which reorders messages.
    pub jitter: Duration,
    /// Drop every final ACCEPTED (to test a lost final ack).
    pub drop_accepted: u32,
    /// How long the vehicle takes over each message it receives, one at a time (the Python
    /// mock takes about 90 µs), and a pause of `stall.1` after every `stall.0` messages (its
    /// garbage collector, an autopilot writing to storage). Messages wait their turn in order.
    pub service: Duration,
    pub stall: Option<(u32, Duration)>,
}

impl LinkModel {
    /// The round trip of one message on an idle link: what `sortie upload`'s vehicle probe
    /// measures and starts a transfer's timers from.
    pub fn idle_round_trip(&self) -> Duration {
        self.latency * 2 + self.service
    }

    /// Like the Python mock on loopback: 30 µs away, 85 µs of work a message, a 5 ms pause
    /// every 150 (its idle round trip is about 150 µs, most of it its own).
    pub fn mock_like(loss: f64) -> Self {
        LinkModel {
            latency: Duration::from_micros(30),
            service: Duration::from_micros(85),
            stall: Some((150, Duration::from_millis(5))),
            loss,
            ..Default::default()
        }
    }

    /// `loss` each way, a tenth of the datagrams duplicated, up to 0.4 ms of jitter (which
    /// reorders them).
    pub fn lossy(loss: f64) -> Self {
        LinkModel {
            loss,
            duplicate: 0.1,
            jitter: Duration::from_micros(400),
            ..Default::default()
        }
    }

    /// Like the fast vehicle (`examples/fast_vehicle.rs`) over loopback: 40 µs each way, 5 µs
    /// a message.
    pub fn loopback_like(loss: f64) -> Self {
        LinkModel {
            latency: Duration::from_micros(40),
            service: Duration::from_micros(5),
            loss,
            ..Default::default()
        }
    }
}

impl Default for LinkModel {
    fn default() -> Self {
        LinkModel {
            loss: 0.0,
            duplicate: 0.0,
            latency: Duration::from_micros(300),
            jitter: Duration::ZERO,
            drop_accepted: 0,
            service: Duration::ZERO,
            stall: None,
        }
    }
}

pub struct Run<T> {
    pub result: Result<T, super::LinkError>,
    pub elapsed: Duration,
    pub sent_by_gcs: Vec<MavMessage>,
}

/// The MISSION_ITEM_INT copies among `msgs`: what an upload costs the vehicle.
pub fn items_in(msgs: &[MavMessage]) -> usize {
    msgs.iter()
        .filter(|m| matches!(m, MavMessage::MISSION_ITEM_INT(_)))
        .count()
}

impl<T> Run<T> {
    /// The item copies the ground station sent.
    pub fn items_sent(&self) -> usize {
        items_in(&self.sent_by_gcs)
    }

    /// The item requests the ground station sent: what a download costs the vehicle.
    pub fn requests_sent(&self) -> usize {
        self.sent_by_gcs
            .iter()
            .filter(|m| matches!(m, MavMessage::MISSION_REQUEST_INT(_)))
            .count()
    }
}

/// Download [`mission`]`(n)` over `link` from a vehicle that holds it.
pub fn download_mission(
    n: usize,
    link: LinkModel,
    seed: u64,
    limit: Duration,
) -> Run<Vec<MISSION_ITEM_INT_DATA>> {
    let mut v = [Vehicle::new(VEHICLE, VehicleOptions::default())];
    v[0].mission = mission(n);
    let download = super::pipelined::download::Download::new(
        VEHICLE,
        super::Autopilot::ArduPilot,
        super::Timing::default(),
    );
    run(download, &mut v, link, seed, limit)
}

/// Run `transfer` against `vehicles` (messages from all of them reach the transfer) until it
/// ends, or fail once `limit` of simulated time has passed (a machine that never ends).
pub fn run<T: Transfer>(
    mut transfer: T,
    vehicles: &mut [Vehicle],
    link: LinkModel,
    seed: u64,
    limit: Duration,
) -> Run<T::Output> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut drop_accepted = link.drop_accepted;
    // (delivery time, to_vehicle index or usize::MAX for the GCS, from, message)
    let mut flight: Vec<(Duration, usize, Peer, MavMessage)> = Vec::new();
    let mut sent_by_gcs = Vec::new();
    let mut now = Duration::ZERO;
    let mut out = Vec::new();
    transfer.start(now, &mut out);
    let mut post = |now: Duration,
                    to: usize,
                    from: Peer,
                    msgs: &mut Vec<MavMessage>,
                    flight: &mut Vec<(Duration, usize, Peer, MavMessage)>,
                    rng: &mut ChaCha8Rng| {
        for m in msgs.drain(..) {
            if let MavMessage::MISSION_ACK(a) = &m
                && a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED
                && to == usize::MAX
                && drop_accepted > 0
            {
                drop_accepted -= 1;
                continue;
            }
            let copies = if rng.random_bool(link.duplicate) {
                2
            } else {
                1
            };
            for _ in 0..copies {
                if rng.random_bool(link.loss) {
                    continue;
                }
                let jitter = link.jitter.mul_f64(rng.random::<f64>());
                flight.push((now + link.latency + jitter, to, from, m.clone()));
            }
        }
    };
    for m in &out {
        sent_by_gcs.push(m.clone());
    }
    for v in 0..vehicles.len() {
        let mut copy = out.clone();
        post(now, v, GCS, &mut copy, &mut flight, &mut rng);
    }
    out.clear();
    let tick = Duration::from_millis(10);
    let mut next_vehicle_tick = tick;
    // When each vehicle is free to take its next message, and how many it has taken.
    let mut busy_until = vec![Duration::ZERO; vehicles.len()];
    let mut served = vec![0u32; vehicles.len()];
    loop {
        if let Status::Done(result) = transfer.poll() {
            return Run {
                result,
                elapsed: now,
                sent_by_gcs,
            };
        }
        let next_msg = flight.iter().map(|f| f.0).min();
        let mut t = transfer.deadline().max(now).min(next_vehicle_tick);
        if let Some(m) = next_msg {
            t = t.min(m);
        }
        now = t;
        if now > limit {
            return Run {
                result: Err(super::LinkError::Protocol(format!(
                    "the transfer did not end within {limit:?} of simulated time"
                ))),
                elapsed: now,
                sent_by_gcs,
            };
        }
        if let Some(i) = flight.iter().position(|f| f.0 <= now) {
            let to = flight[i].1;
            if to != usize::MAX && busy_until[to] > now {
                // The vehicle is busy: everything due for it waits, in order.
                let free = busy_until[to];
                for f in flight.iter_mut().filter(|f| f.1 == to && f.0 <= now) {
                    f.0 = free;
                }
                continue;
            }
            if to != usize::MAX {
                served[to] += 1;
                let pause = link
                    .stall
                    .filter(|&(every, _)| every > 0 && served[to].is_multiple_of(every))
                    .map_or(Duration::ZERO, |(_, d)| d);
                busy_until[to] = now + link.service + pause;
            }
            let (_, to, from, msg) = flight.remove(i);
            if to == usize::MAX {
                let header = MavHeader {
                    system_id: u32::from(from.system),
                    component_id: from.component,
                    sequence: 0,
                };
                transfer.on_message(now, &header, &msg, &mut out);
            } else {
                let mut replies = Vec::new();
                vehicles[to].on_message(now, &msg, &mut replies);
                let from = vehicles[to].peer;
                post(
                    now + link.service,
                    usize::MAX,
                    from,
                    &mut replies,
                    &mut flight,
                    &mut rng,
                );
            }
        } else if now >= next_vehicle_tick {
            next_vehicle_tick = now + tick;
            for v in vehicles.iter_mut() {
                let mut replies = Vec::new();
                v.on_tick(now, &mut replies);
                let from = v.peer;
                post(now, usize::MAX, from, &mut replies, &mut flight, &mut rng);
            }
        } else {
            transfer.on_tick(now, &mut out);
        }
        if !out.is_empty() {
            for m in &out {
                tracing::trace!(t = now.as_secs_f64(), "gcs sends {m:?}");
            }
            sent_by_gcs.extend(out.iter().cloned());
            for v in 0..vehicles.len() {
                let mut copy = out.clone();
                post(now, v, GCS, &mut copy, &mut flight, &mut rng);
            }
            out.clear();
        }
    }
}

/// A mission of `n` items with varied commands, frames and params (item 0 = home).
pub fn mission(n: usize) -> Vec<MISSION_ITEM_INT_DATA> {
    (0..n)
        .map(|i| {
            let (command, frame) = match i {
                0 => (MavCmd::MAV_CMD_NAV_WAYPOINT, MavFrame::MAV_FRAME_GLOBAL),
                1 => (
                    MavCmd::MAV_CMD_NAV_TAKEOFF,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                ),
                _ if i % 7 == 3 => (MavCmd::MAV_CMD_DO_CHANGE_SPEED, MavFrame::MAV_FRAME_MISSION),
                _ if i % 5 == 4 => (
                    MavCmd::MAV_CMD_NAV_LOITER_TURNS,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                ),
                _ => (
                    MavCmd::MAV_CMD_NAV_WAYPOINT,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                ),
            };
            MISSION_ITEM_INT_DATA {
                seq: i as u16,
                command,
                frame,
                param1: (i % 4) as f32 * 1.5,
                param2: 30.0 + i as f32 * 0.125,
                param3: -(i as f32),
                param4: if i % 2 == 0 { f32::NAN } else { 90.0 },
                x: -353_632_620 + i as i32 * 1_013,
                y: 1_491_652_370 - i as i32 * 777,
                z: 100.0 + i as f32 * 0.1,
                autocontinue: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                ..Default::default()
            }
        })
        .collect()
}
