//! What the upload, download and clear state machines share: the peer they talk to, the
//! timing policy, the retransmit-timeout estimator and the filter for incoming messages.
//!
//! The machines are sans-IO (after MAVSDK's transfer client): they are fed incoming messages
//! and the time, and return the messages to send. Time is a [`Duration`] since an arbitrary
//! origin chosen by the driver, so tests run them on fake time over a lossy in-memory link.

use super::LinkError;
use mavlink::MavHeader;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavMessage, MavMissionType};
use std::time::Duration;

/// The system and component a transfer talks to (the vehicle's autopilot), and ours.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peer {
    pub system: u8,
    pub component: u8,
}

/// Our identity on the link: a ground station (MAV_COMP_ID_MISSIONPLANNER).
pub const GCS: Peer = Peer {
    system: 255,
    component: 190,
};

/// How long to wait and how often to try again.
///
/// `timeout` and `retries` are the spec's give-up bound (1.5 s, 5 retries): a transfer fails
/// once it has made no progress for `timeout × (retries + 1)`. Within that bound a lost message
/// is resent much sooner, after a retransmit timeout estimated from the round trips seen so far
/// (as TCP does), starting at `initial_rto` and never below `min_rto`; each unanswered resend
/// doubles it, up to `timeout`. On a lossless link nothing is ever resent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    pub timeout: Duration,
    pub retries: u32,
    pub initial_rto: Duration,
    pub min_rto: Duration,
    /// Items requested at once while downloading.
    pub download_window: u16,
    /// Items sent ahead of the vehicle's requests while uploading.
    pub upload_window: u16,
    /// A round trip measured before the transfer (by the probe), which its timers start from
    /// instead of `initial_rto`.
    pub measured_rtt: Option<Duration>,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            timeout: Duration::from_millis(1500),
            retries: 5,
            initial_rto: Duration::from_millis(250),
            min_rto: Duration::from_micros(300),
            download_window: 8,
            upload_window: 8,
            measured_rtt: None,
        }
    }
}

impl Timing {
    /// No progress for this long ends the transfer.
    pub fn give_up_after(&self) -> Duration {
        self.timeout * (self.retries + 1)
    }
}

/// Copies of a transfer's first message (MISSION_COUNT, MISSION_REQUEST_LIST), sent at once.
/// With no round trip measured yet, a first round in which every copy or every answer is lost
/// costs the whole initial timeout (250 ms, twenty times a 1 000-item upload to a fast vehicle
/// on loopback). Each copy gets through and back with (1 - p)², so all of k fail with
/// (1 - (1 - p)²)^k: at 20 % loss each way 4.7 % of transfers with three copies, 0.6 % with
/// five. The vehicle answers each copy; the answers after the first change nothing.
pub(crate) const FIRST_COPIES: usize = 5;

/// Resends at the plain estimate before the timeout starts doubling.
const FREE_RESENDS: u32 = 2;

/// Round trips the timeout looks back on.
const RECENT: usize = 8;

/// Retransmit timeout: twice the slowest of the last [`RECENT`] round trips, backed off
/// (doubled) while resends go unanswered.
///
/// Not RFC 6298's smoothed mean plus four deviations: the first round trips of an upload are
/// slow (cold caches, a vehicle waking, the first window queued at once: 2 ms where later ones
/// take 0.1 ms, measured on loopback), and the smoothed estimate took 22 samples to come back
/// below 1 ms after nine at 2 ms (computed), every loss in that stretch waiting out a timeout
/// several times too long. A window of recent samples forgets them after eight, and still
/// follows a vehicle whose answers jitter (the slowest recent one sets the timeout).
#[derive(Debug, Clone)]
pub(crate) struct Rto {
    srtt: Option<f64>,
    shortest: Option<f64>,
    recent: [f64; RECENT],
    samples: usize,
    backoff: u32,
    /// Resends at the plain estimate before the timeout starts doubling.
    free_resends: u32,
    /// Raised by each timeout found spurious (see [`Rto::spurious_timeout`]).
    floor: Duration,
    timing: Timing,
}

impl Rto {
    pub(crate) fn new(timing: Timing) -> Self {
        let mut rto = Rto {
            srtt: None,
            shortest: None,
            recent: [0.0; RECENT],
            samples: 0,
            backoff: 0,
            free_resends: FREE_RESENDS,
            floor: timing.min_rto,
            timing,
        };
        // A round trip measured before (by the probe) sets the estimate, not the shortest
        // round trip: the probe's is its slowest answer.
        if let Some(rtt) = timing.measured_rtt {
            rto.sample(rtt);
            rto.shortest = None;
        }
        rto
    }

    /// An estimator that doubles the timeout from the first unanswered resend, as RFC 6298
    /// does: for the spec-paced upload, whose vehicle has to take or reject every copy. The
    /// downloads keep the free resends: a lost request costs nothing on the vehicle's side,
    /// and the spec download starts a new pass when MAVSDK's budget of five answers is spent.
    pub(crate) fn doubling(timing: Timing) -> Self {
        Rto {
            free_resends: 0,
            ..Rto::new(timing)
        }
    }

    /// A timeout that fired although the answer was on its way (the vehicle answered the copy
    /// before the resend): the vehicle's answers take longer than the round trips seen, now
    /// and then, so no timeout shorter than twice the one that fired is taken again (the Eifel
    /// response, RFC 4015, in its simplest form), up to four smoothed round trips.
    ///
    /// Before any round trip was sampled nothing is known to be spurious: the floor would be
    /// raised from the initial timeout, and every later one would wait the whole spec
    /// timeout (a 200-item read-back whose first request and first item both went twice took
    /// 30 s of simulated time at 20 % loss instead of 0.1 s).
    pub(crate) fn spurious_timeout(&mut self) {
        if self.samples == 0 {
            return;
        }
        let cap = (self.smoothed() * 4).max(self.timing.min_rto);
        self.floor = (self.base() * 2).min(cap).min(self.timing.timeout);
    }

    /// A round trip. Clamped to four times the smoothed one: an answer that came that late
    /// was most likely the vehicle's own re-request after a lost one (ArduPilot's comes after
    /// a second), not the link slowing down; a link that does slow down is followed within a
    /// few samples all the same.
    pub(crate) fn sample(&mut self, rtt: Duration) {
        let r = match self.srtt {
            Some(s) => rtt.as_secs_f64().min(4.0 * s),
            None => rtt.as_secs_f64(),
        };
        self.srtt = Some(self.srtt.map_or(r, |s| 0.875 * s + 0.125 * r));
        self.shortest = Some(self.shortest.map_or(r, |s| s.min(r)));
        self.recent[self.samples % RECENT] = r;
        self.samples += 1;
        self.backoff = 0;
    }

    /// An answer arrived: the next wait starts from the estimate again.
    pub(crate) fn reset_backoff(&mut self) {
        self.backoff = 0;
    }

    /// An answer came after resends, so it is no round trip (it may answer any of them), and
    /// whether the timeout was too short for the vehicle is not known: Karn's algorithm keeps
    /// the doubled timeout for what is sent next until an answer to a message sent once gives
    /// a round trip ([`Rto::sample`]). Without it a vehicle that slows down (its machine
    /// loaded: MAVSDK's vehicle side answered in 30 ms where the timeout had learned 2 ms)
    /// gets every item asked for five times in 15 ms, and MAVSDK ends a download on an item's
    /// fifth request. Resends within the free ones start the next wait from the estimate
    /// again (an estimator without free resends keeps every doubling: 200-item read-backs
    /// from MAVSDK at 20 % loss take 2.4 s instead of 1.0, and none fails on a loaded machine).
    pub(crate) fn answered_after_resends(&mut self) {
        if self.backoff <= self.free_resends {
            self.backoff = 0;
        }
    }

    /// A resend went unanswered: after the first [`FREE_RESENDS`], wait twice as long each
    /// time. The first ones go out at the plain estimate because on a lossy link most losses
    /// are single, and doubling at once would make every second loss cost several RTOs.
    pub(crate) fn back_off(&mut self) {
        self.backoff = (self.backoff + 1).min(24);
    }

    /// The shortest round trip sampled (zero before any): no answer comes back sooner.
    pub(crate) fn shortest(&self) -> Duration {
        self.shortest
            .map_or(Duration::ZERO, Duration::from_secs_f64)
    }

    /// Whether an answer to a message sent `since` ago can have come back: at least the
    /// shortest round trip sampled has passed. Never before a sample: a zero round trip would
    /// take every answer for one to the latest message.
    pub(crate) fn answerable(&self, since: Duration) -> bool {
        self.shortest.is_some_and(|s| since.as_secs_f64() >= s)
    }

    /// The smoothed round trip (the initial timeout before any sample).
    pub(crate) fn smoothed(&self) -> Duration {
        self.srtt
            .map_or(self.timing.initial_rto, Duration::from_secs_f64)
    }

    /// The timeout before any backing off.
    fn base(&self) -> Duration {
        if self.samples == 0 {
            self.timing.initial_rto
        } else {
            let slowest = self.recent.iter().copied().fold(0.0, f64::max);
            Duration::from_secs_f64(2.0 * slowest).max(self.floor)
        }
    }

    pub(crate) fn current(&self) -> Duration {
        let doublings = self.backoff.saturating_sub(self.free_resends).min(16);
        self.base()
            .saturating_mul(1 << doublings)
            .min(self.timing.timeout)
    }
}

/// When the vehicle was last heard, and whether a message shows it booted again: its MAVLink
/// sequence numbers start from zero at boot. A vehicle silent at least [`REBOOT_SILENCE`], then
/// heard with a sequence number below [`REBOOT_SEQ`] that does not continue the one heard before,
/// has rebooted (a link that dropped out comes back a few messages further on, and a sequence
/// that wrapped round is such a continuation).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Heard {
    last: Option<(Duration, u8)>,
}

const REBOOT_SILENCE: Duration = Duration::from_millis(1000);
const REBOOT_SEQ: u8 = 16;
const CONTINUATION: u8 = 64;

impl Heard {
    /// Note a message from the vehicle; true when it shows a reboot.
    pub(crate) fn note(&mut self, now: Duration, sequence: u8) -> bool {
        let rebooted = self.last.is_some_and(|(t, before)| {
            now - t >= REBOOT_SILENCE
                && sequence < REBOOT_SEQ
                && sequence.wrapping_sub(before) > CONTINUATION
        });
        self.last = Some((now, sequence));
        rebooted
    }

    /// When the vehicle was last heard.
    pub(crate) fn at(&self) -> Option<Duration> {
        self.last.map(|(t, _)| t)
    }
}

/// The outcome of feeding a machine.
#[derive(Debug)]
pub enum Status<T> {
    Busy,
    Done(Result<T, LinkError>),
}

impl<T> Status<T> {
    /// A machine's result once it has one, handed out once (what every `poll` returns).
    pub(crate) fn take(result: &mut Option<Result<T, LinkError>>) -> Self {
        match result.take() {
            Some(r) => Status::Done(r),
            None => Status::Busy,
        }
    }
}

/// Progress of a transfer, for the progress line: items done out of total.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Progress {
    pub done: usize,
    pub total: usize,
}

/// A mission transfer driven by messages and time.
pub trait Transfer {
    type Output;
    /// The first messages to send.
    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>);
    /// Feed one incoming message (any message from anyone: the machine filters).
    fn on_message(
        &mut self,
        now: Duration,
        header: &MavHeader,
        msg: &MavMessage,
        out: &mut Vec<MavMessage>,
    );
    /// Feed the time; call at or after [`Transfer::deadline`].
    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>);
    /// When the machine next wants [`Transfer::on_tick`].
    fn deadline(&self) -> Duration;
    /// `Done` once the transfer has ended; the result is handed out once.
    fn poll(&mut self) -> Status<Self::Output>;
    fn progress(&self) -> Progress;
    /// Resends so far (every message sent again because an answer did not come).
    fn retries(&self) -> u32;
}

/// Whether a mission message comes from the vehicle we talk to and is meant for us: other
/// vehicles on a shared link, other ground stations' traffic and stale messages of other plan
/// types must never steer a transfer.
pub(crate) fn from_peer(header: &MavHeader, peer: Peer) -> bool {
    header.system_id == u32::from(peer.system) && header.component_id == peer.component
}

pub(crate) fn for_us(target_system: u8, target_component: u8) -> bool {
    (target_system == GCS.system || target_system == 0)
        && (target_component == GCS.component || target_component == 0)
}

pub(crate) fn is_mission(t: MavMissionType) -> bool {
    t == MavMissionType::MAV_MISSION_TYPE_MISSION
}

/// `items` addressed to `peer` as mission items, checked to be numbered 0, 1, 2 … and to fit
/// a 16-bit sequence number.
pub(crate) fn addressed_items(
    peer: Peer,
    items: &[MISSION_ITEM_INT_DATA],
) -> Result<Vec<MISSION_ITEM_INT_DATA>, LinkError> {
    if items.len() > usize::from(u16::MAX) {
        return Err(LinkError::InvalidMission(format!(
            "{} items do not fit a 16-bit sequence number",
            items.len()
        )));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, it)| {
            if usize::from(it.seq) != i {
                return Err(LinkError::InvalidMission(format!(
                    "item {i} carries sequence number {}",
                    it.seq
                )));
            }
            Ok(MISSION_ITEM_INT_DATA {
                target_system: peer.system,
                target_component: peer.component,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                ..*it
            })
        })
        .collect()
}

/// A MISSION_ACK from us to the vehicle.
pub(crate) fn ack(peer: Peer, result: mavlink::dialects::common::MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(mavlink::dialects::common::MISSION_ACK_DATA {
        target_system: peer.system,
        target_component: peer.component,
        mavtype: result,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_answer_is_taken_as_possible_before_a_round_trip_was_sampled() {
        // The probe's round trip seeds the timeout but not the shortest round trip; before an
        // upload's own first sample every INVALID_SEQUENCE was taken for a rejection of the
        // latest copy, and each drew another item beyond the window (items 8 to 32 with item 0
        // lost, in the simulated 20 % loss run of examples/upload_sim, row 10, seed 1).
        let mut rto = Rto::new(Timing {
            measured_rtt: Some(Duration::from_millis(2)),
            ..Timing::default()
        });
        assert!(!rto.answerable(Duration::from_secs(1)));
        rto.sample(Duration::from_millis(1));
        assert!(!rto.answerable(Duration::from_micros(999)));
        assert!(rto.answerable(Duration::from_millis(1)));
    }

    #[test]
    fn rto_follows_samples_and_backs_off_to_the_timeout() {
        let timing = Timing::default();
        let mut rto = Rto::new(timing);
        assert_eq!(rto.current(), timing.initial_rto);
        for _ in 0..50 {
            rto.sample(Duration::from_millis(10));
        }
        let settled = rto.current();
        assert!(
            // Twice the round trip once the variance has settled.
            settled >= Duration::from_millis(20) && settled < Duration::from_millis(21),
            "{settled:?}"
        );
        rto.back_off();
        rto.back_off();
        assert_eq!(rto.current(), settled);
        rto.back_off();
        assert!(rto.current() >= settled * 2 - Duration::from_micros(10));
        for _ in 0..20 {
            rto.back_off();
        }
        assert_eq!(rto.current(), timing.timeout);
        rto.reset_backoff();
        assert_eq!(rto.current(), settled);
    }

    #[test]
    fn a_slow_start_is_forgotten_after_a_window_of_samples() {
        // Measured on loopback: the first window answers in 2 ms, the rest in 0.1 ms.
        let mut rto = Rto::new(Timing::default());
        for _ in 0..9 {
            rto.sample(Duration::from_millis(2));
        }
        assert_eq!(rto.current(), Duration::from_millis(4));
        for _ in 0..RECENT {
            rto.sample(Duration::from_micros(100));
        }
        // The floor, where a smoothed mean plus four deviations still stood above 1 ms.
        assert_eq!(rto.current(), Timing::default().min_rto);
        // One slow answer among fast ones sets the timeout at once.
        rto.sample(Duration::from_micros(350));
        assert_eq!(rto.current(), Duration::from_micros(700));
    }
}
