//! Upload: MISSION_COUNT, then the items, until MISSION_ACK ACCEPTED.
//!
//! The vehicle drives the transfer by asking for one item after another; we answer
//! MISSION_REQUEST and MISSION_REQUEST_INT alike (ArduPilot still asks with the deprecated one)
//! with MISSION_ITEM_INT. What this machine adds to the spec, and why:
//! - **A window of items in flight.** A request for item `s` says the vehicle holds every item
//!   before `s`; we keep items `s .. s + window` sent. ArduPilot and PX4 take any item whose seq
//!   is the one they want next, requested or not, so on a lossless link each item is on its way
//!   before it is asked for and the vehicle never waits a round trip. A lost request then costs
//!   nothing (the next request says more), where stop-and-wait loses a retransmit timeout.
//! - **Go-back on loss, by copy numbers.** A vehicle drops every item after a missing one.
//!   ArduPilot (and the Python mock) answers each with MISSION_ACK INVALID_SEQUENCE and nothing
//!   else (never fatal here); some vehicles also ask for the item they want again (the mock's
//!   `--wrong-seq rerequest`); PX4 answers nothing and asks again on its own 250 ms timer,
//!   which leaves our timer to find losses. A rejection carries no seq, but the vehicle
//!   answers the copies it gets in the order we sent them. So every copy we send is numbered
//!   and logged, and we keep a lower bound on the copy the vehicle last took (the *pin*): its
//!   n-th rejection since then is of a copy numbered at least pin + n. Once that is beyond the
//!   latest copy of the item it wants, it got past that copy without taking it: the copy was
//!   lost, and the window is sent again from it at once, as TCP's fast retransmit does,
//!   instead of waiting for a timer of at least a millisecond (a lossless item takes about ten
//!   microseconds on loopback). Every other rejection is of a copy sent before, and expected:
//!   the queue behind a loss, the copies of a go-back or of a timer round that a slow vehicle
//!   already held, the second copies of redundancy. (On a link seen to reorder, one answer
//!   more is asked for.) This replaced counts of expected
//!   rejections with expiry times and a wait of two round trips after each recovery, which
//!   guessed how long a slow vehicle takes to work through its queue: when it took longer,
//!   its rejections made us send the next burst, and on simulated time a vehicle like the
//!   Python mock was sent 50 copies of every item (see `note_rejected`, and BENCHMARKS.md).
//! - **A retransmit timer** (timeout estimated from the round trips, counted from the later of
//!   the copy's sending and the window's last move) sends the wanted item again, and one
//!   beyond the furthest sent (the vehicle may hold them all if every request was lost; but
//!   never more than a window and one item per round past the wanted one), when
//!   neither requests nor rejections of copies sent after the wanted one's latest come (a
//!   vehicle still rejecting older copies is working through its queue, and each of its
//!   answers puts the timer off); the window closes to two items and opens again by
//!   one per item taken. The items between go again only once the vehicle shows it lacks them
//!   (see `frto`): a vehicle that only paused holds them. A second timeout in a row resends
//!   the whole range.
//! - A repeated request for the wanted item is the answer to one more copy the vehicle did not
//!   take (from a vehicle that asks again with each rejection), and counts by the same rule; the
//!   vehicle's own re-request timer fires long after ours.
//! - **Redundancy.** On a link that loses much (a go-back or timer in more than one step in
//!   eight), every item goes out twice: one loss then costs nothing instead of a round trip.
//! - A request overtaken by a later one shows a reordering link: the window closes to two.
//! - A request for an item before the wanted one (a stale duplicate, or a vehicle that started
//!   over) is answered with that item unless it was sent less than one timeout ago.
//! - NO_SPACE or ERROR in answer to MISSION_COUNT is retried once after `timeout`: ArduPilot
//!   answers so for about a second after boot. A second refusal is final.
//! - **Restarts.** If the vehicle is still heard but ignores our resends (it finished and its
//!   final ACK was lost, or it dropped the upload), the upload starts again from MISSION_COUNT
//!   rather than assuming success: success is reported only on MISSION_ACK ACCEPTED after
//!   every item was sent.
//! - **Reboots.** A vehicle that falls silent for a second and comes back with its MAVLink
//!   sequence numbers started again from zero has rebooted and lost the upload: the upload
//!   starts again at once from MISSION_COUNT, and the report says at which item.
//! - The first MISSION_COUNT is sent [`FIRST_COUNTS`] times (see `start`).
//! - On a real error (a NACK, a request beyond the mission, giving up) we send
//!   MISSION_ACK OPERATION_CANCELLED so the vehicle returns to idle.

use crate::link::LinkError;
use crate::link::transfer::{
    FIRST_COPIES, Heard, Peer, Progress, Rto, Status, Timing, Transfer, ack, addressed_items,
    for_us, from_peer, is_mission,
};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MavMessage, MavMissionResult,
    MavMissionType,
};
use std::time::Duration;

/// What a count carries in the log of copies (no item has this number).
const COUNT_COPY: u16 = u16::MAX;

/// Why a go-back happens when F-RTO (see `Upload::frto`) finds the vehicle lacks the items after
/// the one the timer resent.
const FRTO_LACKS: &str = "F-RTO: lacks the items after the timer's";

/// Copies of the first MISSION_COUNT ([`FIRST_COPIES`]). Five against three, against the fast
/// vehicle at 20 % loss, 30 seeds run in pairs: mean 63.5 → 40.9 ms, medians 28.7 and 29.4 ms
/// (BENCHMARKS.md). A repeated count before any item restarts nothing (vehicles ask for item 0
/// again), and the extra requests for item 0 are counted as answers to these copies (see
/// `pin`).
const FIRST_COUNTS: usize = FIRST_COPIES;

/// On a link seen to reorder, answers overtake one another and the count of answers since the
/// vehicle last took an item can include one to a copy before it: a go-back then asks for one
/// answer more. (On simulated time with 10 % duplicates and 0.2 ms jitter: 0.304 s and 8.8
/// copies of each item without, 0.473 s and 6.6 copies with one more, 0.679 s and 6.9 with two;
/// the unit test with 2 ms jitter sends more than 6 copies of each item without.)
const REORDER_MARGIN: u64 = 1;

/// Redundancy: on a link that loses much, every item goes out twice, so that a single loss
/// costs nothing instead of a go-back (a round trip, and the window sent again). Switched on
/// when more than [`LOSSY_ON`] of the window's steps needed a go-back or a timer resend, off
/// when fewer than [`LOSSY_OFF`] did with items doubled (roughly the square of the loss).
const LOSSY_ON: f64 = 0.12;
const LOSSY_OFF: f64 = 0.005;
/// Weight of the latest step in that estimate: 0.05 while items go once, 0.01 while they go
/// twice. With items doubled at 20 % loss about one step in 25 needs recovery, and at 0.05 the
/// estimate fell below [`LOSSY_OFF`] after 40 to 60 clean steps, a run that follows one
/// recovery in ten (0.96^56): redundancy went off several times an upload, single copies were
/// then lost at 20 %, and timer waits followed until it came back on (the mock's log, seed 5:
/// 8 timer resends between items 142 and 156, 48 ms of a 0.3 s upload). At 0.01 it takes about
/// 230 clean steps (0.96^230 < 0.01 %), and a link that became clean sends about 300 items
/// twice before they go once again.
const LOSS_WEIGHT: f64 = 0.05;
const LOSS_WEIGHT_LOSSY: f64 = 0.01;

/// The window never shrinks below this: with two items in flight a lost request costs
/// nothing, and ArduPilot (which answers a wrong item with INVALID_SEQUENCE only) never waits
/// on its one-second re-request.
const MIN_WINDOW: f64 = 2.0;

/// Timer resends that the vehicle, though heard, leaves unanswered before the upload is
/// started again from MISSION_COUNT.
const UNANSWERED_RESENDS: u32 = 3;

/// What a successful upload reports.
#[derive(Debug, Clone, PartialEq)]
pub struct UploadReport {
    pub items: usize,
    pub retries: u32,
    /// Whole uploads started again (a lost final MISSION_ACK, a vehicle that dropped the
    /// upload, a reboot).
    pub restarts: u32,
    /// The items at which the vehicle was seen to reboot (the upload restarted each time).
    pub reboots: Vec<u16>,
    /// The plan id the vehicle gave the new mission (0 when it does not support ids).
    pub opaque_id: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// MISSION_COUNT sent, no item requested yet.
    Count,
    /// The vehicle refused the count as busy; MISSION_COUNT is sent again at the deadline.
    Busy,
    Items,
    Done,
}

pub struct Upload {
    peer: Peer,
    items: Vec<MISSION_ITEM_INT_DATA>,
    timing: Timing,
    rto: Rto,
    phase: Phase,
    sent_at: Vec<Option<Duration>>,
    sends: Vec<u32>,
    /// Sent again after its first transmission (so a request for the next one cannot be
    /// timed against it: Karn's rule).
    resent: Vec<bool>,
    /// The item the vehicle last asked for (it holds every one before).
    wanted: Option<u16>,
    /// The next item not yet sent since the window last moved or went back.
    next: u16,
    /// One past the furthest item sent in this attempt.
    sent_end: u16,
    /// What each copy sent so far carried (items, and counts as [`COUNT_COPY`]); copies are
    /// numbered from 1 in this order. And the number of each item's latest copy.
    copy_log: Vec<u16>,
    copy_no: Vec<u64>,
    /// Where the vehicle is in that sequence (see [`Upload::note_rejected`]): no later than
    /// the copy it last took, which it answered by asking for `wanted`.
    pin: u64,
    /// Answers since then to copies it did not take: rejections (MISSION_ACK
    /// INVALID_SEQUENCE), and requests for `wanted` again (which some vehicles send with each
    /// rejection). Each is the answer to a distinct later copy.
    rejected_acks: u64,
    repeated_requests: u64,
    /// The link was seen to reorder (a request overtaken by a later one).
    reorders: bool,
    /// A go-back or a timer resend since the window last moved.
    recovered: bool,
    /// After a first timer resend of item `f - 1`: whether the timeout was spurious (the
    /// vehicle was only slow and holds the items after it in its queue) or the vehicle lacks
    /// them. Sending them all again at once, as TCP used to, has a slow vehicle reject every
    /// copy (on simulated time, a vehicle pausing 5 ms every 150 messages was sent 4.7 copies
    /// of each item at window 16, 1.0 with this); instead, when it asks for `f`, one new item
    /// goes out: if it asks for more, the timeout was spurious and nothing is resent; if it
    /// rejects that item, or asks for `f` again, the window goes back to `f` at once (F-RTO,
    /// RFC 5682).
    frto: Option<u16>,
    /// Share of recent steps of the window that needed recovery (exponentially weighted).
    loss: f64,
    /// Send every new item twice (see [`LOSSY_ON`]).
    lossy: bool,
    /// The window in use: closed to [`MIN_WINDOW`] by a timer resend or a reordered request,
    /// opened again by one item per item taken, up to `Timing::upload_window`.
    cwnd: f64,
    count_sent_at: Duration,
    last_progress: Duration,
    deadline: Duration,
    retries: u32,
    restarts: u32,
    reboots: Vec<u16>,
    busy_retries_left: u32,
    /// Timer resends since the vehicle last sent a mission message.
    unanswered: u32,
    /// Timer resends since the window last moved.
    timer_rounds: u32,
    /// When the vehicle was last heard (any message), and whether it rebooted.
    heard: Heard,
    /// When the vehicle last sent a mission message (request or ack).
    last_answer: Option<Duration>,
    result: Option<Result<UploadReport, LinkError>>,
}

impl Upload {
    /// An upload of `items` (seq 0 = home on ArduPilot) to `peer`. Items must be numbered
    /// 0, 1, 2 … in order; they are addressed to `peer` as mission items here.
    pub fn new(
        peer: Peer,
        items: &[MISSION_ITEM_INT_DATA],
        timing: Timing,
    ) -> Result<Self, LinkError> {
        let addressed = addressed_items(peer, items)?;
        let n = addressed.len();
        Ok(Upload {
            peer,
            items: addressed,
            timing,
            rto: Rto::new(timing),
            phase: Phase::Count,
            sent_at: vec![None; n],
            sends: vec![0; n],
            resent: vec![false; n],
            wanted: None,
            next: 0,
            sent_end: 0,
            copy_log: Vec::new(),
            copy_no: vec![0; n],
            pin: 0,
            rejected_acks: 0,
            repeated_requests: 0,
            reorders: false,
            recovered: false,
            frto: None,
            loss: 0.0,
            lossy: false,
            cwnd: f64::from(timing.upload_window.max(1)),
            count_sent_at: Duration::ZERO,
            last_progress: Duration::ZERO,
            deadline: Duration::ZERO,
            retries: 0,
            restarts: 0,
            reboots: Vec::new(),
            busy_retries_left: 1,
            unanswered: 0,
            timer_rounds: 0,
            heard: Heard::default(),
            last_answer: None,
            result: None,
        })
    }

    /// The vehicle sent a mission message (request or ack).
    fn answered(&mut self, now: Duration) {
        self.last_answer = Some(now);
        self.unanswered = 0;
    }

    fn count(&self) -> u16 {
        // Checked in `new`.
        self.items.len() as u16
    }

    fn window(&self) -> u16 {
        (self.cwnd as u16).clamp(1, self.timing.upload_window.max(1))
    }

    fn send_count(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.phase = Phase::Count;
        self.sent_at.iter_mut().for_each(|t| *t = None);
        self.sends.iter_mut().for_each(|s| *s = 0);
        self.resent.iter_mut().for_each(|r| *r = false);
        self.wanted = None;
        self.next = 0;
        self.sent_end = 0;
        self.unanswered = 0;
        self.timer_rounds = 0;
        self.frto = None;
        self.count_sent_at = now;
        // The vehicle starts again from item 0: whatever it answers now is to this count or
        // later.
        self.pin = self.copies();
        self.rejected_acks = 0;
        self.repeated_requests = 0;
        self.log_copy(COUNT_COPY);
        out.push(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.count(),
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }));
        self.deadline = now + self.rto.current();
    }

    fn send_item(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        let i = usize::from(seq);
        out.push(MavMessage::MISSION_ITEM_INT(self.items[i].clone()));
        // Copies sent together (redundancy) are one transmission for timing purposes.
        if self.sent_at[i].is_some_and(|t| t != now) {
            self.resent[i] = true;
        }
        if self.sends[i] > 0 {
            self.retries += 1;
        }
        self.log_copy(seq);
        self.copy_no[i] = self.copies();
        self.sent_at[i] = Some(now);
        self.sends[i] += 1;
        self.sent_end = self.sent_end.max(seq + 1);
    }

    fn log_copy(&mut self, carried: u16) {
        self.copy_log.push(carried);
    }

    /// Copies sent so far: the number of the latest.
    fn copies(&self) -> u64 {
        self.copy_log.len() as u64
    }

    /// An item once, or twice when the link loses much (see [`LOSSY_ON`]). The last item goes
    /// once: a second copy that arrives after the vehicle accepted the upload is an item
    /// outside an upload, which ArduPilot answers with MISSION_ACK ERROR, and a read-back
    /// started just then took that for its own refusal.
    fn send_copies(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        self.send_item(now, seq, out);
        if self.lossy && seq + 1 < self.count() {
            self.send_item(now, seq, out);
        }
    }

    /// Send the items after `next` until the window past `wanted` is full.
    fn fill(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let Some(w) = self.wanted else { return };
        let end = w.saturating_add(self.window()).min(self.count());
        self.next = self.next.max(w);
        while self.next < end {
            self.send_copies(now, self.next, out);
            self.next += 1;
        }
        self.arm();
    }

    /// The timer waits for an answer to the latest copy of the wanted item, and at least a
    /// timeout after the window last moved (RFC 6298 5.3): a vehicle working through a queue of
    /// our items asks for each one long after it went out, and a timer counted from the
    /// sending would fire on every item of a slow vehicle's queue.
    fn arm(&mut self) {
        if let Some(t) = self.wanted.and_then(|w| self.sent_at[usize::from(w)]) {
            self.deadline = t.max(self.last_progress) + self.rto.current();
        }
    }

    /// Send the window again from the wanted item.
    fn go_back(&mut self, now: Duration, why: &'static str, out: &mut Vec<MavMessage>) {
        let Some(w) = self.wanted else { return };
        tracing::debug!(
            t = now.as_secs_f64(),
            wanted = w,
            cwnd = self.cwnd,
            lossy = self.lossy,
            "go back: {why}"
        );
        self.next = w;
        self.fill(now, out);
        self.recovered = true;
    }

    /// The timer's resend. A vehicle that answered nothing for a timeout may be swamped (a
    /// slow autopilot working through a queue of our copies), so, as TCP does after a
    /// timeout, only the wanted item goes again, with one item beyond the furthest sent: if
    /// every request for the window was lost the vehicle holds it all and waits for that one,
    /// which nothing else would send (ArduPilot asks again only after a second). The window
    /// closes to two items and opens again as the vehicle takes items. A second timeout in a
    /// row resends every item from the wanted one to that probe.
    fn timer_resend(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let Some(w) = self.wanted else { return };
        let count = self.count();
        self.shrink();
        self.timer_rounds += 1;
        // One beyond the furthest sent, but no further beyond the wanted item than a window and
        // one item per round since the window last moved: the furthest a vehicle whose every
        // request was lost can be. Without the bound, probes sent before the window last moved
        // stayed ahead of it, on a link that loses most answers rounds came faster than the
        // window moved, and the range a second round resends grew by an item a round (80 %
        // loss, 300 items to the mock: 157 557 copies in 94 s before it gave up).
        let reach = u16::try_from(self.timer_rounds).unwrap_or(u16::MAX);
        let probe = self
            .sent_end
            .min(
                w.saturating_add(self.timing.upload_window.max(1))
                    .saturating_add(reach),
            )
            .min(count - 1);
        self.recovered = true;
        if self.timer_rounds > 1 {
            self.frto = None;
            for seq in w..=probe {
                self.send_copies(now, seq, out);
            }
            self.next = probe + 1;
        } else {
            // The items between stay sent for now (F-RTO, RFC 5682; see `frto`).
            self.send_copies(now, w, out);
            if probe > w {
                self.send_copies(now, probe, out);
            }
            self.next = self.next.max(probe + 1);
            // Nothing follows the last item: its ACK or a second timeout decides.
            self.frto = (w + 1 < count).then_some(w + 1);
        }
        self.arm();
    }

    fn fail(&mut self, error: LinkError, cancel: bool, out: &mut Vec<MavMessage>) {
        if cancel {
            out.push(ack(
                self.peer,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ));
        }
        self.phase = Phase::Done;
        self.result = Some(Err(error));
    }

    fn on_request(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        let count = self.count();
        if count == 0 {
            return;
        }
        if seq >= count {
            let e = LinkError::Protocol(format!(
                "the vehicle requested item {seq} of a {count}-item mission"
            ));
            return self.fail(e, true, out);
        }
        if matches!(self.phase, Phase::Count | Phase::Busy) {
            // A vehicle answers MISSION_COUNT with a request for item 0. Any other request
            // now is of the upload before a restart, answered late by a vehicle working
            // through its queue: taken for the answer, it set the wanted item there while the
            // vehicle started again from 0, and the two never met again (simulated mock-like
            // vehicle at 20 % loss, window 1: gave up after 9 s with the vehicle at item 26).
            if seq != 0 {
                return;
            }
            // Timed from the latest MISSION_COUNT even when it was resent: if the answer was
            // to an earlier one the sample is too short, which only makes the next resend
            // early, and later items give clean samples. Without it item 0 would wait on the
            // initial 250 ms whenever the count had to be resent.
            if self.wanted.is_none() {
                self.rto.sample(now - self.count_sent_at);
            }
            self.phase = Phase::Items;
        }
        match self.wanted {
            Some(w) if seq == w => {
                // Asked again, with a rejection (`--wrong-seq rerequest` on the mock) or on the
                // vehicle's own re-request timer (which fires long after ours).
                if self.lacks_items_after_timeout() {
                    self.go_back(now, FRTO_LACKS, out);
                } else {
                    self.repeated_requests += 1;
                    self.note_rejected(now, out);
                }
            }
            Some(w) if seq < w => {
                // A request overtaken by a later one: the link reorders, and every reordered
                // item in a window costs a go-back. Keep few items in flight.
                self.shrink();
                self.reorders = true;
                if self.sent_at[usize::from(seq)].is_none_or(|t| now - t >= self.rto.current()) {
                    self.send_item(now, seq, out);
                }
            }
            // A request for an item after one not yet sent in this attempt: the vehicle
            // cannot hold it, so the request is of an attempt before a restart, delivered late
            // (taken as progress, it ended a restarted upload with a vehicle at item 0).
            _ if seq > self.sent_end => {}
            _ => {
                // Karn: time only items sent once, so a sample is never of a resend.
                if seq > 0
                    && !self.resent[usize::from(seq - 1)]
                    && let Some(t) = self.sent_at[usize::from(seq - 1)]
                {
                    self.rto.sample(now - t);
                }
                let taken = self.wanted.map_or(1, |w| seq - w);
                self.cwnd =
                    (self.cwnd + f64::from(taken)).min(f64::from(self.timing.upload_window.max(1)));
                self.advance_pin(self.wanted.unwrap_or(0), seq);
                self.wanted = Some(seq);
                self.timer_rounds = 0;
                let recovered = std::mem::take(&mut self.recovered);
                self.note_loss(recovered);
                match self.frto {
                    // The vehicle took the timer's copy (or the original) of the item before:
                    // one new item shows whether it holds those after.
                    Some(f) if seq == f && self.sent_end < count => {
                        self.send_copies(now, self.sent_end, out);
                        self.next = self.next.max(self.sent_end);
                    }
                    // It took items sent before the timeout: it was only slow.
                    Some(f) if seq > f => self.frto = None,
                    _ => {}
                }
                self.last_progress = now;
                self.rto.reset_backoff();
                self.fill(now, out);
            }
        }
    }

    /// A rejection or a repeated request while F-RTO waits on the item after the one the timer
    /// resent (see `frto`): the vehicle lacks the items after it. Ends the wait.
    fn lacks_items_after_timeout(&mut self) -> bool {
        let lacks = self.frto.is_some() && self.frto == self.wanted;
        if lacks {
            self.frto = None;
        }
        lacks
    }

    /// A timer resend: the vehicle may be swamped (a slow autopilot, a radio with a full
    /// buffer), so the window closes to [`MIN_WINDOW`] and opens again by one item per item
    /// taken (TCP after a retransmit timeout).
    fn shrink(&mut self) {
        self.cwnd = MIN_WINDOW;
    }

    /// Update the loss estimate as the window moves (`recovered`: this step needed a go-back or
    /// a timer resend), and switch redundancy on or off.
    fn note_loss(&mut self, recovered: bool) {
        let x = if recovered { 1.0 } else { 0.0 };
        let weight = if self.lossy {
            LOSS_WEIGHT_LOSSY
        } else {
            LOSS_WEIGHT
        };
        self.loss += weight * (x - self.loss);
        if !self.lossy && self.loss > LOSSY_ON {
            self.lossy = true;
        } else if self.lossy && self.loss < LOSSY_OFF {
            self.lossy = false;
        }
    }

    /// An INVALID_SEQUENCE: the vehicle got an item it does not want now.
    fn on_rejection(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.phase != Phase::Items {
            return;
        }
        if self.lacks_items_after_timeout() {
            return self.go_back(now, FRTO_LACKS, out);
        }
        self.rejected_acks += 1;
        self.note_rejected(now, out);
    }

    /// The vehicle took items `from .. to` (it asks for `to`): move the pin to the earliest
    /// copy it can have taken `to - 1` from. Before it took `from` it rejected as many copies
    /// after the pin as it answered so; then it took items in order: the first copy of `from`
    /// after those, then the first copy of `from + 1` after that one, and so on. (Starting
    /// from the pin itself, the walk found the first copies of items that a go-back had to
    /// send again, as the vehicle had rejected them, and a go-back then needed a window's
    /// worth of rejections more: on simulated time 20 % loss took 0.163 s instead of 0.110 s.
    /// If the walk finds no copy, which cannot be, the pin stays: that only asks for more
    /// evidence before a go-back.)
    fn advance_pin(&mut self, from: u16, to: u16) {
        let mut at = self.pin + self.rejected_acks.max(self.repeated_requests);
        for item in from..to {
            let start = usize::try_from(at).unwrap_or(usize::MAX);
            match self
                .copy_log
                .get(start..)
                .and_then(|rest| rest.iter().position(|&c| c == item))
            {
                Some(i) => at += i as u64 + 1,
                None => return,
            }
        }
        self.pin = at;
        self.rejected_acks = 0;
        self.repeated_requests = 0;
    }

    /// Fail the upload once it has made no progress for the give-up bound, naming the step and
    /// what was heard from the vehicle. Checked on the timer and on every rejection: a vehicle
    /// that keeps rejecting would otherwise keep the upload alive, as its rejections put the
    /// timer off and their go-backs arm it again.
    fn give_up_if_stalled(&mut self, now: Duration, out: &mut Vec<MavMessage>) -> bool {
        if now.saturating_sub(self.last_progress) < self.timing.give_up_after() {
            return false;
        }
        let count = self.count();
        let step = match (self.phase, self.wanted) {
            (Phase::Items, Some(h)) if h + 1 == count => {
                format!("no MISSION_ACK after the last of {count} items")
            }
            (Phase::Items, Some(h)) => {
                format!("item {} of {count} was never requested", h + 1)
            }
            _ => format!("MISSION_COUNT ({count} items) was never answered"),
        };
        // Whether the vehicle went quiet altogether, was heard after it stopped asking (a
        // heartbeat), or kept rejecting what it was sent tells an operator where to look.
        let step = match (self.heard.at(), self.last_answer) {
            (_, Some(a)) if a > self.last_progress => {
                format!("{step}; the vehicle still answers but rejects every item it is sent")
            }
            // Before any item there was no upload for the vehicle to drop.
            (Some(t), _) if t > self.last_progress && self.phase != Phase::Items => {
                format!("{step}; the vehicle is still heard but never answered the count")
            }
            (Some(t), _) if t > self.last_progress => {
                format!("{step}; the vehicle is still heard, so it dropped the upload")
            }
            (Some(t), _) => format!(
                "{step}; nothing heard from the vehicle for {:.1} s",
                (now - t).as_secs_f64()
            ),
            (None, _) => format!("{step}; nothing heard from the vehicle since the start"),
        };
        let e = LinkError::Timeout {
            step,
            retries: self.retries,
        };
        self.fail(e, true, out);
        true
    }

    /// A rejection, or a request for the wanted item again: go back if it proves the latest
    /// copy of the wanted item lost, or put the timer off while the vehicle is still working
    /// through copies sent before it.
    ///
    /// The vehicle answers every copy it gets, in order, and a copy it does not take with a
    /// rejection (ArduPilot) or a rejection and a request for what it wants (some vehicles;
    /// counted once, as the larger of the two counts, so that losing one of the pair loses
    /// nothing). So the n-th such answer since it took the copy at `pin` or later is to a copy
    /// numbered `pin + n` or later. Once that is beyond the wanted item's latest copy (with
    /// redundancy, the second of the two sent together), the vehicle got past every copy of it
    /// without taking one. A lost answer only delays the proof; a duplicated datagram can make a
    /// go-back that was not needed, which costs a window of copies but never a second one:
    /// the go-back's copies are the latest now. (Asking for one answer more everywhere, against
    /// duplicates, was slower on simulated time: 0.126 s against 0.110 s at 20 % loss; only a
    /// link seen to reorder gets one more, see [`REORDER_MARGIN`].)
    ///
    /// While the answer may still be to a copy sent before the latest, the vehicle has not
    /// reached that copy: the timer waits for it to fall silent. Without this, a vehicle that
    /// paused for longer than the timeout came back to a queue of the timer's copies, and
    /// while it worked through them the timer fired again and again and added more.
    fn note_rejected(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.give_up_if_stalled(now, out) {
            return;
        }
        let Some(w) = self.wanted else { return };
        // An item never sent has latest copy 0, before every answer: it goes out.
        let latest = self.copy_no[usize::from(w)];
        let answers = self.rejected_acks.max(self.repeated_requests);
        let margin = if self.reorders { REORDER_MARGIN } else { 0 };
        if self.pin + answers > latest + margin {
            self.go_back(now, "rejections", out);
        } else if self.pin + answers <= latest {
            self.deadline = self.deadline.max(now + self.rto.current());
        }
    }

    fn on_ack(&mut self, now: Duration, a: &MISSION_ACK_DATA, out: &mut Vec<MavMessage>) {
        use MavMissionResult::*;
        let count = self.count();
        // ACCEPTED can only be ours once the last item went out in this attempt.
        let all_sent = count == 0 || self.sent_at[usize::from(count - 1)].is_some();
        match a.mavtype {
            MAV_MISSION_ACCEPTED => {
                let finished = match self.phase {
                    Phase::Items => all_sent,
                    Phase::Count => count == 0,
                    Phase::Busy | Phase::Done => false,
                };
                // An early ACCEPTED is stale (a previous transfer's, duplicated): never success.
                if finished {
                    self.phase = Phase::Done;
                    self.result = Some(Ok(UploadReport {
                        items: self.items.len(),
                        retries: self.retries,
                        restarts: self.restarts,
                        reboots: std::mem::take(&mut self.reboots),
                        opaque_id: a.opaque_id,
                    }));
                }
            }
            MAV_MISSION_INVALID_SEQUENCE => self.on_rejection(now, out),
            // Answers to the counts sent before the pause (the first goes out [`FIRST_COUNTS`]
            // times), and refusals sooner after a count than any answer to it could come: a
            // stale answer to items sent before a restart.
            MAV_MISSION_NO_SPACE | MAV_MISSION_ERROR
                if self.phase == Phase::Busy
                    || (self.phase == Phase::Count
                        && self.restarts > 0
                        && now - self.count_sent_at < self.rto.smoothed() / 2) => {}
            MAV_MISSION_NO_SPACE | MAV_MISSION_ERROR
                if self.phase == Phase::Count && self.busy_retries_left > 0 =>
            {
                self.busy_retries_left -= 1;
                self.retries += 1;
                self.phase = Phase::Busy;
                self.deadline = now + self.timing.timeout;
            }
            MAV_MISSION_NO_SPACE => self.fail(LinkError::NoSpace { count }, true, out),
            MAV_MISSION_DENIED => self.fail(LinkError::Denied, false, out),
            MAV_MISSION_OPERATION_CANCELLED => {
                let during = match self.wanted {
                    None => "the mission count".to_owned(),
                    Some(h) => format!("item {h} of {count}"),
                };
                self.fail(LinkError::Cancelled { during }, false, out)
            }
            _ if self.phase == Phase::Items
                && all_sent
                && (self.unanswered > 0 || self.sends[usize::from(count - 1)] > 1) =>
            {
                // The vehicle may have finished (its ACCEPTED lost) and now refuses our resend
                // of the last items: start again rather than guess.
                self.restart(now, out);
            }
            // Not a refusal of the mission (that names a field or the space): a vehicle that
            // does not take items sent ahead of its requests. The upload goes again as the spec
            // has it.
            MAV_MISSION_ERROR if self.phase == Phase::Items => {
                let at = self.wanted.unwrap_or(0);
                let e = LinkError::NotPipelined(format!(
                    "it answered MAV_MISSION_ERROR at item {at} of {count}"
                ));
                self.fail(e, true, out)
            }
            result => {
                let what = match (self.phase, self.wanted) {
                    (Phase::Items, Some(h)) => format!("item {h} of {count}"),
                    _ => format!("the mission count ({count} items)"),
                };
                self.fail(LinkError::Nack { what, result }, true, out)
            }
        }
    }

    fn on_reboot(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let at = self.wanted.unwrap_or(0);
        self.reboots.push(at);
        if self.reboots.len() > self.timing.retries as usize {
            let e = LinkError::Timeout {
                step: format!(
                    "the vehicle rebooted {} times during the upload (last at item {at} of {})",
                    self.reboots.len(),
                    self.count()
                ),
                retries: self.retries,
            };
            return self.fail(e, false, out);
        }
        tracing::info!(
            system = self.peer.system,
            "the vehicle rebooted at item {at}: upload restarted"
        );
        // ArduPilot refuses uploads for about a second after boot: allow the busy retry again.
        self.busy_retries_left = 1;
        self.last_progress = now;
        self.restarts += 1;
        self.rto.reset_backoff();
        self.send_count(now, out);
    }

    fn restart(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.restarts >= self.timing.retries {
            let e = LinkError::Timeout {
                step: format!(
                    "the vehicle is heard but does not finish the upload of {} items, {} uploads in a row",
                    self.count(),
                    self.restarts + 1
                ),
                retries: self.retries,
            };
            return self.fail(e, true, out);
        }
        self.restarts += 1;
        self.retries += 1;
        self.rto.reset_backoff();
        self.send_count(now, out);
    }
}

impl Transfer for Upload {
    type Output = UploadReport;

    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        tracing::debug!(t = now.as_secs_f64(), items = self.count(), "upload starts");
        self.last_progress = now;
        self.send_count(now, out);
        if let Some(count) = out.last().cloned() {
            for _ in 1..FIRST_COUNTS {
                out.push(count.clone());
                self.log_copy(COUNT_COPY);
            }
        }
    }

    fn on_message(
        &mut self,
        now: Duration,
        header: &MavHeader,
        msg: &MavMessage,
        out: &mut Vec<MavMessage>,
    ) {
        if self.phase == Phase::Done || !from_peer(header, self.peer) {
            return;
        }
        if self.heard.note(now, header.sequence) {
            return self.on_reboot(now, out);
        }
        #[allow(deprecated)] // MISSION_REQUEST is what ArduPilot sends
        match msg {
            MavMessage::MISSION_REQUEST_INT(r)
                if for_us(r.target_system, r.target_component) && is_mission(r.mission_type) =>
            {
                self.answered(now);
                self.on_request(now, r.seq, out)
            }
            MavMessage::MISSION_REQUEST(r)
                if for_us(r.target_system, r.target_component) && is_mission(r.mission_type) =>
            {
                self.answered(now);
                self.on_request(now, r.seq, out)
            }
            MavMessage::MISSION_ACK(a)
                if for_us(a.target_system, a.target_component) && is_mission(a.mission_type) =>
            {
                self.on_ack(now, a, out);
                self.answered(now);
            }
            _ => {}
        }
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.phase == Phase::Done || now < self.deadline {
            return;
        }
        if self.give_up_if_stalled(now, out) {
            return;
        }
        let count = self.count();
        match self.phase {
            Phase::Busy => self.send_count(now, out),
            Phase::Items => {
                // Resends unanswered although the vehicle asked for the last item (its final
                // ACK was lost and it is idle), or although it is heard and has asked for
                // nothing for a whole timeout (it has no upload going any more, or it would
                // have asked again on its own timer): start again. A heartbeat alone is no
                // proof: a vehicle that pauses (the Python mock collecting garbage) still
                // sends them, and restarting it after three quick resends sent the
                // whole mission again.
                let heard_since_answer = match (self.heard.at(), self.last_answer) {
                    (Some(h), Some(a)) => h > a && now - a >= self.timing.timeout,
                    (Some(_), None) => true,
                    _ => false,
                };
                let last_asked = self.wanted.is_some_and(|w| w + 1 == count);
                if self.unanswered >= UNANSWERED_RESENDS && (heard_since_answer || last_asked) {
                    return self.restart(now, out);
                }
                self.unanswered += 1;
                tracing::debug!(t = now.as_secs_f64(), wanted = ?self.wanted, rto = ?self.rto.current(), late = ?(now - self.deadline), cwnd = self.cwnd, "timer resend");
                self.rto.back_off();
                self.timer_resend(now, out);
            }
            _ => {
                self.retries += 1;
                self.rto.back_off();
                self.send_count(now, out);
            }
        }
    }

    fn deadline(&self) -> Duration {
        self.deadline
    }

    fn poll(&mut self) -> Status<UploadReport> {
        match self.result.take() {
            Some(r) => Status::Done(r),
            None => Status::Busy,
        }
    }

    fn progress(&self) -> Progress {
        let total = self.items.len();
        let done = match self.phase {
            Phase::Done => total,
            _ => self.wanted.map_or(0, usize::from),
        };
        Progress { done, total }
    }

    fn retries(&self) -> u32 {
        self.retries
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::sim::{self, LinkModel, VEHICLE, Vehicle, VehicleOptions};

    const LIMIT: Duration = Duration::from_secs(120);

    fn upload(
        n: usize,
        vopts: VehicleOptions,
        link: LinkModel,
        seed: u64,
    ) -> (sim::Run<UploadReport>, Vehicle) {
        upload_with_window(n, vopts, link, Timing::default().upload_window, seed)
    }

    fn upload_with_window(
        n: usize,
        vopts: VehicleOptions,
        link: LinkModel,
        window: u16,
        seed: u64,
    ) -> (sim::Run<UploadReport>, Vehicle) {
        let items = sim::mission(n);
        let mut v = [Vehicle::new(VEHICLE, vopts)];
        let timing = Timing {
            upload_window: window,
            ..Timing::default()
        };
        let up = Upload::new(VEHICLE, &items, timing).unwrap();
        let run = sim::run(up, &mut v, link, seed, LIMIT);
        let [v] = v;
        (run, v)
    }

    fn same_mission(a: &[MISSION_ITEM_INT_DATA], b: &[MISSION_ITEM_INT_DATA]) {
        assert_eq!(a.len(), b.len());
        crate::link::verify::compare(a, b, sim::EXACT).unwrap();
    }

    #[test]
    fn lossless_upload_sends_each_item_once() {
        let (run, v) = upload(60, VehicleOptions::default(), LinkModel::default(), 1);
        let report = run.result.unwrap();
        assert_eq!((report.items, report.retries, report.restarts), (60, 0, 0));
        same_mission(&v.mission, &sim::mission(60));
        assert_eq!(sim::items_in(&run.sent_by_gcs), 60);
    }

    #[test]
    fn old_style_requests_are_answered_too() {
        let vopts = VehicleOptions {
            old_requests: true,
            ..Default::default()
        };
        let (run, v) = upload(10, vopts, LinkModel::default(), 1);
        run.result.unwrap();
        same_mission(&v.mission, &sim::mission(10));
    }

    #[test]
    fn lossy_duplicating_reordering_links_still_deliver_the_whole_mission() {
        let link = LinkModel {
            loss: 0.2,
            duplicate: 0.1,
            jitter: Duration::from_millis(2),
            ..Default::default()
        };
        for seed in 0..40 {
            let (run, v) = upload(120, VehicleOptions::default(), link, seed);
            let report = run.result.unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert!(report.retries > 0);
            same_mission(&v.mission, &sim::mission(120));
            // Fast resends, not the vehicle's 1 s timer, carry the transfer.
            assert!(
                run.elapsed < Duration::from_secs(10),
                "seed {seed}: {:?}",
                run.elapsed
            );
            // Duplicates must not snowball into resending everything many times over.
            let items_sent = sim::items_in(&run.sent_by_gcs);
            // Each item goes out twice once the link is seen to be lossy, and every reordered
            // or lost item sends the window again; here the jitter is seven times the
            // latency, so nearly every datagram overtakes another. A lost final ACK costs a
            // whole second upload. If rejections of our own copies were taken for losses,
            // each go-back would cause the next and this would grow without bound.
            let attempts = report.restarts as usize + 1;
            assert!(
                items_sent <= 120 * 6 * attempts,
                "seed {seed}: {items_sent} items sent"
            );
        }
    }

    #[test]
    fn ardupilot_style_vehicles_do_not_cost_a_second_per_lost_request() {
        // ArduPilot answers a repeated item with INVALID_SEQUENCE only, and re-requests after
        // 1 s of silence: 20 % loss would cost about 0.4 s per item without a guess at the
        // lost request.
        let vopts = VehicleOptions {
            quiet_invalid_sequence: true,
            old_requests: true,
            ..Default::default()
        };
        let link = LinkModel {
            loss: 0.2,
            ..Default::default()
        };
        for seed in 0..20 {
            let (run, v) = upload(120, vopts.clone(), link, seed);
            run.result.unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            same_mission(&v.mission, &sim::mission(120));
            assert!(
                run.elapsed < Duration::from_secs(5),
                "seed {seed}: {:?}",
                run.elapsed
            );
        }
    }

    #[test]
    fn every_window_delivers_the_mission_and_a_wider_one_is_faster() {
        let link = LinkModel {
            loss: 0.2,
            ..Default::default()
        };
        let vopts = VehicleOptions {
            quiet_invalid_sequence: true,
            old_requests: true,
            nack_idle_items: true,
            ..Default::default()
        };
        let items = sim::mission(200);
        let mut median = Vec::new();
        for window in [1u16, 2, 8] {
            let timing = Timing {
                upload_window: window,
                ..Timing::default()
            };
            let mut times = Vec::new();
            for seed in 0..9 {
                let mut v = [Vehicle::new(VEHICLE, vopts.clone())];
                let up = Upload::new(VEHICLE, &items, timing).unwrap();
                let run = sim::run(up, &mut v, link, seed, LIMIT);
                run.result
                    .unwrap_or_else(|e| panic!("window {window}, seed {seed}: {e}"));
                same_mission(&v[0].mission, &items);
                times.push(run.elapsed);
            }
            times.sort();
            median.push(times[times.len() / 2]);
        }
        // Simulated time, so this is no benchmark: items in flight save round trips.
        assert!(median[2] < median[0] / 2, "{median:?}");
    }

    #[test]
    fn a_slow_vehicle_that_stalls_is_not_flooded_with_copies() {
        // The Python mock's way: 90 µs per message, and now and then a pause of several
        // timeouts. A pause makes the timer resend; the vehicle then answers its whole queue,
        // old copies and resends alike, and rejects the resends: those rejections must not be
        // taken for losses, nor must every queued item time out.
        let link = LinkModel {
            service: Duration::from_micros(90),
            stall: Some((150, Duration::from_millis(5))),
            ..Default::default()
        };
        let n = 1000;
        for seed in 0..3 {
            let (run, v) = upload(n, VehicleOptions::default(), link, seed);
            let report = run.result.unwrap();
            same_mission(&v.mission, &sim::mission(n));
            let sent = sim::items_in(&run.sent_by_gcs);
            // Busy 90 ms and paused about 30 ms: never more than half as long again.
            let busy = Duration::from_micros(90) * n as u32 + Duration::from_millis(35);
            assert!(
                run.elapsed < busy * 3 / 2,
                "seed {seed}: {:?} for {busy:?} of work, {sent} items sent, {report:?}",
                run.elapsed
            );
            assert!(sent < n * 5 / 4, "seed {seed}: {sent} items sent for {n}");
        }
    }

    #[test]
    fn a_vehicle_close_by_that_pauses_is_not_flooded_at_any_window() {
        // Its round trip when idle is mostly its own work, so the timeout is short, and each
        // pause lasts many timeouts: the timer rounds queue copies behind it, and the
        // vehicle's answers to them, long after, must neither fire the timer again nor count
        // as losses. (At a window of 1 this once sent 50 copies of every item.)
        let n = 400;
        for window in [1, 2, 8] {
            for seed in 0..3 {
                let (run, v) = upload_with_window(
                    n,
                    VehicleOptions::default(),
                    LinkModel::mock_like(0.0),
                    window,
                    seed,
                );
                let report = run
                    .result
                    .unwrap_or_else(|e| panic!("window {window}: {e}"));
                same_mission(&v.mission, &sim::mission(n));
                let sent = sim::items_in(&run.sent_by_gcs);
                assert!(
                    sent < n * 5 / 4,
                    "window {window}, seed {seed}: {sent} items sent for {n}, {report:?}"
                );
            }
        }
    }

    #[test]
    fn a_vehicle_close_by_that_pauses_is_not_flooded_at_20_percent_loss() {
        let n = 1000;
        for seed in 0..10 {
            let (run, v) = upload_with_window(
                n,
                VehicleOptions::default(),
                LinkModel::mock_like(0.2),
                8,
                seed,
            );
            let report = run.result.unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            same_mission(&v.mission, &sim::mission(n));
            // Twice over with redundancy, and the queue behind each double loss (3.6 copies
            // of each item on 20 seeds); a flood sends dozens.
            let sent = sim::items_in(&run.sent_by_gcs);
            let attempts = report.restarts as usize + 1;
            assert!(
                sent < n * 6 * attempts,
                "seed {seed}: {sent} items sent for {n}, {report:?}"
            );
        }
    }

    #[test]
    fn a_vehicle_that_pauses_is_only_restarted_once_it_has_finished() {
        // A restart sends the whole mission again. The only good reason on this link is a
        // lost final ACK, after which the vehicle holds the mission: so every restart must
        // follow an upload the vehicle completed. (A pausing vehicle still sends heartbeats;
        // taking those for an abandoned upload restarted it mid-way, and late answers to the
        // abandoned upload then set the wanted item far from the vehicle's, which at window 1
        // on seed 8 never recovered.)
        let n = 1000;
        for window in [1, 8] {
            for seed in 0..12 {
                let (run, v) = upload_with_window(
                    n,
                    VehicleOptions::default(),
                    LinkModel::mock_like(0.2),
                    window,
                    seed,
                );
                let report = run
                    .result
                    .unwrap_or_else(|e| panic!("window {window} seed {seed}: {e}"));
                same_mission(&v.mission, &sim::mission(n));
                assert_eq!(
                    v.uploads_completed,
                    report.restarts + 1,
                    "window {window} seed {seed}: restarted mid-upload, {report:?}"
                );
            }
        }
    }

    #[test]
    fn a_link_too_lossy_fails_loudly_never_silently() {
        let link = LinkModel {
            loss: 0.85,
            ..Default::default()
        };
        let mut failures = 0;
        for seed in 0..10 {
            let (run, v) = upload(100, VehicleOptions::default(), link, seed);
            match run.result {
                Ok(_) => same_mission(&v.mission, &sim::mission(100)),
                Err(LinkError::Timeout { step, retries }) => {
                    failures += 1;
                    assert!(retries > 0);
                    assert!(
                        step.contains("never") || step.contains("MISSION_ACK"),
                        "{step}"
                    );
                    assert!(
                        run.elapsed
                            <= Timing::default().give_up_after() * 2 * 6 + Duration::from_secs(20)
                    );
                }
                Err(e) => panic!("unexpected {e}"),
            }
        }
        assert!(failures > 0);
    }

    #[test]
    fn a_link_that_loses_most_messages_is_not_flooded() {
        // Each timer round moved the probe one item further, so on a link losing most answers
        // the range that a second round resends grew by an item a round and every round sent
        // all of it: 300 items at 60 % loss took up to 69 copies of each (20 715 in all), and at
        // 80 % to the Python mock 157 557 copies in 94 s. Bounded, at most 31 here.
        let link = LinkModel {
            loss: 0.6,
            ..Default::default()
        };
        for seed in 0..4 {
            let (run, _) = upload(300, VehicleOptions::default(), link, seed);
            let copies = sim::items_in(&run.sent_by_gcs);
            assert!(
                copies <= 45 * 300,
                "seed {seed}: {copies} copies of 300 items"
            );
        }
    }

    /// How often redundancy went off after it had been on, as the vehicle's link saw it: every
    /// item's first transmission goes through `send_copies`, two copies back to back while
    /// redundancy is on, one while it is off.
    fn redundancy_offs(sent: &[MavMessage]) -> u32 {
        let seqs: Vec<u16> = sent
            .iter()
            .filter_map(|m| match m {
                MavMessage::MISSION_ITEM_INT(it) => Some(it.seq),
                _ => None,
            })
            .collect();
        let last = seqs.iter().copied().max().unwrap_or(0);
        let mut first_sent = std::collections::HashSet::new();
        let (mut was_doubled, mut offs) = (false, 0);
        for (k, &seq) in seqs.iter().enumerate() {
            // The last item always goes once (see `send_copies`).
            if !first_sent.insert(seq) || seq == last {
                continue;
            }
            let doubled = seqs.get(k + 1) == Some(&seq);
            if was_doubled && !doubled {
                offs += 1;
            }
            was_doubled = doubled;
        }
        offs
    }

    #[test]
    fn redundancy_stays_on_while_the_link_stays_lossy() {
        // With items doubled at 20 % loss about one step in 25 needs recovery; an estimate with
        // a short memory fell below the switch-off level after a clean run of 40 to 60 steps
        // and sent single copies into the loss until it came back on (off 2 to 4 times per
        // upload on these seeds with a weight of 0.05).
        let link = LinkModel {
            loss: 0.2,
            ..Default::default()
        };
        for seed in 0..6 {
            let (run, _) = upload(1000, VehicleOptions::default(), link, seed);
            assert!(run.result.is_ok(), "seed {seed}: {:?}", run.result);
            let offs = redundancy_offs(&run.sent_by_gcs);
            assert_eq!(offs, 0, "seed {seed}: redundancy went off {offs} times");
        }
    }

    #[test]
    fn a_lost_final_ack_restarts_rather_than_guessing() {
        for nack_idle_items in [false, true] {
            let vopts = VehicleOptions {
                nack_idle_items,
                ..Default::default()
            };
            let link = LinkModel {
                drop_accepted: 1,
                ..Default::default()
            };
            let (run, v) = upload(20, vopts, link, 3);
            let report = run.result.unwrap();
            assert_eq!(report.restarts, 1);
            assert_eq!(v.uploads_completed, 2);
            same_mission(&v.mission, &sim::mission(20));
        }
    }

    #[test]
    fn nack_no_space_and_silence_are_named() {
        let vopts = VehicleOptions {
            nack: Some((5, MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)),
            ..Default::default()
        };
        let (run, _) = upload(10, vopts, LinkModel::default(), 1);
        let e = run.result.unwrap_err();
        assert!(
            matches!(&e, LinkError::Nack { what, result: MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME } if what == "item 5 of 10"),
            "{e}"
        );
        assert!(e.to_string().contains("MAV_MISSION_UNSUPPORTED_FRAME"));
        assert!(matches!(
            run.sent_by_gcs.last(),
            Some(MavMessage::MISSION_ACK(a)) if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED
        ));

        let vopts = VehicleOptions {
            max_items: Some(8),
            ..Default::default()
        };
        let (run, _) = upload(10, vopts, LinkModel::default(), 1);
        assert!(matches!(run.result, Err(LinkError::NoSpace { count: 10 })));
        // One retry 1.5 s later in case the vehicle was only busy booting, then the error.
        assert!(run.elapsed < Duration::from_secs(2), "{:?}", run.elapsed);

        let vopts = VehicleOptions {
            silent_after: Some(6),
            ..Default::default()
        };
        let (run, _) = upload(10, vopts, LinkModel::default(), 1);
        match run.result {
            Err(LinkError::Timeout { step, retries }) => {
                assert!(
                    step.starts_with("item 7 of 10 was never requested; nothing heard"),
                    "{step}"
                );
                assert!(retries >= 5);
            }
            other => panic!("{other:?}"),
        }
        let bound = Timing::default().give_up_after();
        assert!(run.elapsed >= bound && run.elapsed < bound + Duration::from_secs(2));
    }

    #[test]
    fn busy_at_boot_is_retried_once() {
        // Busy for a second after boot, as ArduPilot is.
        let vopts = VehicleOptions {
            busy_for: Duration::from_secs(1),
            ..Default::default()
        };
        let (run, v) = upload(10, vopts, LinkModel::default(), 1);
        assert_eq!(run.result.unwrap().retries, 1);
        same_mission(&v.mission, &sim::mission(10));
    }

    #[test]
    fn other_vehicles_traffic_never_steers_the_upload() {
        let items = sim::mission(15);
        let other = Peer {
            system: 8,
            component: 1,
        };
        // Both vehicles hear our messages (a shared link) and the other one, not filtering by
        // target, answers too.
        let mut v = [
            Vehicle::new(VEHICLE, VehicleOptions::default()),
            Vehicle::new(other, VehicleOptions::default()),
        ];
        let up = Upload::new(VEHICLE, &items, Timing::default()).unwrap();
        let run = sim::run(up, &mut v, LinkModel::default(), 1, LIMIT);
        assert_eq!(run.result.unwrap().retries, 0);
        same_mission(&v[0].mission, &items);
        // The other vehicle's requests and acks were not answered: one copy of each item.
        assert_eq!(sim::items_in(&run.sent_by_gcs), 15);
    }

    /// Feed `up` a request for `seq` at `ms` from a vehicle whose MAVLink sequence is `mseq`.
    fn request(up: &mut Upload, ms: u64, mseq: u8, seq: u16, out: &mut Vec<MavMessage>) {
        let h = MavHeader {
            system_id: 7,
            component_id: 1,
            sequence: mseq,
        };
        let r =
            MavMessage::MISSION_REQUEST_INT(mavlink::dialects::common::MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 255,
                target_component: 190,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            });
        up.on_message(Duration::from_millis(ms), &h, &r, out);
    }

    /// Feed `up` a MISSION_ACK with `result` from the vehicle at `at`.
    fn vehicle_ack(
        up: &mut Upload,
        at: Duration,
        result: MavMissionResult,
        out: &mut Vec<MavMessage>,
    ) {
        let h = MavHeader {
            system_id: 7,
            component_id: 1,
            sequence: 0,
        };
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: result,
            ..Default::default()
        });
        up.on_message(at, &h, &ack, out);
    }

    fn heartbeat(up: &mut Upload, ms: u64, mseq: u8, out: &mut Vec<MavMessage>) {
        let h = MavHeader {
            system_id: 7,
            component_id: 1,
            sequence: mseq,
        };
        let hb = MavMessage::HEARTBEAT(mavlink::dialects::common::HEARTBEAT_DATA::default());
        up.on_message(Duration::from_millis(ms), &h, &hb, out);
    }

    /// A 40-item upload whose first 20 items were asked for, one per millisecond, the vehicle's
    /// MAVLink sequence numbers counting up from `first_mseq`.
    fn twenty_items_in(first_mseq: u8) -> (Upload, Vec<MavMessage>) {
        let mut up = Upload::new(VEHICLE, &sim::mission(40), Timing::default()).unwrap();
        let mut out = Vec::new();
        up.start(Duration::ZERO, &mut out);
        for k in 0..20u16 {
            request(
                &mut up,
                1 + u64::from(k),
                first_mseq.wrapping_add(k as u8),
                k,
                &mut out,
            );
        }
        out.clear();
        (up, out)
    }

    #[test]
    fn a_vehicle_heard_that_never_answers_the_count_is_not_said_to_have_dropped_an_upload() {
        let mut up = Upload::new(VEHICLE, &sim::mission(10), Timing::default()).unwrap();
        let mut out = Vec::new();
        up.start(Duration::ZERO, &mut out);
        let mut result = None;
        for ms in (0..20_000u64).step_by(50) {
            if ms % 1000 == 500 {
                heartbeat(&mut up, ms, (ms / 1000) as u8, &mut out);
            }
            up.on_tick(Duration::from_millis(ms), &mut out);
            if let Status::Done(r) = up.poll() {
                result = Some(r);
                break;
            }
        }
        match result {
            Some(Err(LinkError::Timeout { step, .. })) => assert!(
                step.starts_with("MISSION_COUNT (10 items) was never answered; the vehicle is still heard but never answered the count"),
                "{step}"
            ),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn after_a_restart_late_answers_to_the_upload_before_are_ignored() {
        let (mut up, mut out) = twenty_items_in(100);
        heartbeat(&mut up, 1520, 0, &mut out);
        assert!(matches!(out.as_slice(), [MavMessage::MISSION_COUNT(_)]));
        out.clear();
        // A request the vehicle sent before it rebooted, delivered late: the vehicle now
        // starts from item 0, so it is no answer to the new count.
        request(&mut up, 1521, 1, 20, &mut out);
        assert_eq!(sim::items_in(&out), 0, "{out:?}");
        assert_eq!(up.progress().done, 0);
        request(&mut up, 1522, 2, 0, &mut out);
        assert!(
            matches!(out.first(), Some(MavMessage::MISSION_ITEM_INT(i)) if i.seq == 0),
            "{out:?}"
        );
    }

    #[test]
    fn a_vehicle_back_from_silence_with_its_sequence_restarted_has_rebooted() {
        let (mut up, mut out) = twenty_items_in(100);
        // 1.5 s of silence, then a heartbeat numbered from zero again.
        heartbeat(&mut up, 1520, 0, &mut out);
        assert!(
            matches!(out.as_slice(), [MavMessage::MISSION_COUNT(c)] if c.count == 40),
            "{out:?}"
        );
        assert_eq!(up.reboots, vec![19]);

        // A link that only dropped out comes back further on in the sequence (here wrapped
        // round from 250): no reboot.
        let (mut up, mut out) = twenty_items_in(250);
        heartbeat(&mut up, 1520, 20, &mut out);
        assert!(out.is_empty(), "{out:?}");
        assert!(up.reboots.is_empty());
    }

    #[test]
    fn a_vehicle_rebooting_again_and_again_fails_naming_it() {
        let items = sim::mission(10);
        let timing = Timing::default();
        let mut up = Upload::new(VEHICLE, &items, timing).unwrap();
        let mut out = Vec::new();
        up.start(Duration::ZERO, &mut out);
        let mut t = 0;
        for _ in 0..=timing.retries {
            request(&mut up, t + 1, 50, 0, &mut out);
            heartbeat(&mut up, t + 1200, 0, &mut out);
            t += 1300;
        }
        match up.poll() {
            Status::Done(Err(LinkError::Timeout { step, .. })) => {
                assert!(step.contains("rebooted 6 times"), "{step}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_vehicle_that_rejects_every_item_is_given_up_on() {
        // Rejections put the timer off while they may be of older copies, and prove losses
        // that send the window again: neither may keep an upload that makes no progress
        // alive past the give-up bound.
        let timing = Timing::default();
        let mut up = Upload::new(VEHICLE, &sim::mission(20), timing).unwrap();
        let mut out = Vec::new();
        up.start(Duration::ZERO, &mut out);
        request(&mut up, 1, 0, 0, &mut out);
        let bound = timing.give_up_after();
        let mut t = Duration::from_millis(2);
        let status = loop {
            match up.poll() {
                Status::Busy if t < bound * 2 => {}
                status => break status,
            }
            let rejected = MavMissionResult::MAV_MISSION_INVALID_SEQUENCE;
            vehicle_ack(&mut up, t, rejected, &mut out);
            if t >= up.deadline() {
                up.on_tick(t, &mut out);
            }
            t += Duration::from_micros(200);
        };
        match status {
            Status::Done(Err(LinkError::Timeout { step, .. })) => {
                assert!(step.contains("item 1 of 20"), "{step}");
                assert!(step.contains("rejects every item"), "{step}");
                assert!(
                    t <= bound + Duration::from_millis(100),
                    "gave up after {t:?}"
                );
            }
            other => panic!("{other:?} after {t:?}"),
        }
    }

    #[test]
    fn an_early_accepted_is_not_success() {
        let items = sim::mission(3);
        let mut up = Upload::new(VEHICLE, &items, Timing::default()).unwrap();
        let mut out = Vec::new();
        up.start(Duration::ZERO, &mut out);
        let accepted = MavMissionResult::MAV_MISSION_ACCEPTED;
        vehicle_ack(&mut up, Duration::from_millis(1), accepted, &mut out);
        assert!(matches!(up.poll(), Status::Busy));
        let bad_seq = Upload::new(VEHICLE, &items[1..], Timing::default());
        assert!(matches!(bad_seq, Err(LinkError::InvalidMission(_))));
    }
}
