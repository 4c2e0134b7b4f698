//! Upload: MISSION_COUNT, then each item the vehicle asks for, until MISSION_ACK ACCEPTED.
//!
//! One machine for both strategies ([`Strategy`]). As the protocol is written
//! ([`Pace::spec`]) one message of ours is in flight at a time and the vehicle drives the
//! transfer, so every vehicle side takes it: PX4's `mavlink_mission.cpp`, which ignores an item
//! with another seq than the one it wants and asks again every 250 ms; MAVSDK's
//! `MissionRawServer`, which asks again every 0.5 s and gives up silently after five requests
//! for one item; ArduPilot, which answers a wrong seq with INVALID_SEQUENCE and asks again after
//! a second. Pipelined ([`Pace::pipelined`], ArduPilot only) the items up to `window` beyond the
//! one asked for go out at once: ArduPilot takes any item whose seq is the one it wants next,
//! requested or not, and asks for at most one item per 20 ms main loop, so stop-and-wait costs
//! it 9.6 s for 479 items where 8 items in flight take 1.2 s (ArduPlane SITL).
//!
//! What the spec leaves open, and how it is read here:
//! - **Our own resends.** "A timeout is set for every message that requires a response": an
//!   item needs one (the next request, or the ACK). Left to the vehicle's own re-requests, a
//!   link that loses a fifth of the messages each way fails MAVSDK's five requests of 0.5 s
//!   for one item in 0.6 % of items (0.36⁵), 95 % of 479-item uploads. So the wanted item goes
//!   again after the retransmit timeout measured on the link (twice the slowest recent round
//!   trip, doubling while unanswered, never longer than the spec's 1.5 s), and only that item:
//!   a vehicle that only paused is not sent a window of copies to work through, each of them
//!   another message to pause over. On a vehicle pausing 20 ms every 40 messages (the
//!   stalling row of `examples/upload_sim`, 479 items) a pipelined machine that resent windows
//!   sent over 50 copies per item, where the example cuts a run off; this one sends 1.4 and
//!   takes 0.4 s. A timeout found spurious (the vehicle asks for more items than the resent
//!   one) raises the timeout's floor to the one that fired.
//! - **Go-back.** A vehicle discards every item after one it lacks, so once it shows it lacks
//!   the wanted item (it asks for it again, or, pipelined, rejects three items after it with
//!   INVALID_SEQUENCE: TCP's fast retransmit, once per item) the items after go again when it
//!   asks for the next one. The timer resends the wanted item alone: the vehicle may only be
//!   slow, with the items after in its queue. If ArduPilot rejects that lone copy it holds the
//!   item and its requests since were lost: the next few items go at once (a burst, see
//!   [`Upload::send_past_held`]) and it asks past the one it wanted.
//! - **A re-request** of the wanted item is answered with it again, unless a copy went out
//!   less than a round trip ago: the vehicle asked before that copy could reach it.
//! - **Stale requests.** A request for an item before the wanted one is an old message
//!   (duplicated or overtaken on the link): it is not answered. A request for an item after
//!   one not yet sent in this attempt cannot belong to it (a delayed request of an upload
//!   before a restart): it is ignored, and so is every request before item 0 was asked for.
//! - **The final ACK.** ACCEPTED counts only once the last item has been sent in this attempt.
//!   The last item goes once (never ahead of its request twice): a copy arriving after the
//!   vehicle accepted is answered ERROR by ArduPilot. If the vehicle is silent after the last
//!   item, it goes again: PX4 answers a repeat of the last item after a finished upload with
//!   ACCEPTED again (`handle_mission_item_both`), ArduPilot with ERROR and MAVSDK with nothing.
//!   An ERROR then, or silence after [`UNANSWERED_RESENDS`] of them while the vehicle is still
//!   heard, starts the upload again from MISSION_COUNT: success is never assumed.
//! - **Busy.** MISSION_COUNT answered with ERROR means busy on PX4 (a download it has not seen
//!   end: it stays so for up to 5 s) and for a moment after boot on ArduPilot (NO_SPACE too):
//!   the count goes again after the spec's timeout, up to `retries` times (NO_SPACE once: a
//!   second is a real refusal).
//! - **Reboots**: a vehicle heard again with its MAVLink sequence started from zero lost the
//!   upload; it starts again at once (see [`Heard`]).
//! - On a real error (a NACK, a request beyond the mission, giving up) MISSION_ACK
//!   OPERATION_CANCELLED returns the vehicle to idle.

use super::LinkError;
use super::autopilot::{Autopilot, Strategy};
use super::transfer::{
    Heard, Peer, Progress, Rto, Status, Timing, Transfer, ack, addressed_items, for_us, from_peer,
    is_mission,
};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MavMessage, MavMissionResult,
    MavMissionType,
};
use std::time::Duration;

/// Resends of the last item, unanswered while the vehicle is heard, before the upload starts
/// again (the vehicle finished and its ACK was lost, or it dropped the upload).
const UNANSWERED_RESENDS: u32 = 3;

/// Timeouts in a row on one item that keep the timeout as it is because the vehicle answered
/// since the resend before (see [`Upload::on_tick`]).
const ANSWERED_TIMEOUTS: u32 = 3;

/// Rejections past the wanted item's latest copy that show it lost. Two: one can be a
/// datagram the link duplicated.
const FAST_RETRANSMIT: usize = 2;

/// Items sent at once after one the vehicle surely holds (see [`Upload::send_past_held`]).
/// More is faster at 20 % loss and costs copies at 60 %: in `examples/upload_sim`'s 20 %
/// ArduPilot rows 2 was 5-8 times slower, and up to the window (7) sent 20.4 copies an item
/// in the 60 % upload test.
const BURST: u16 = 4;

/// Times a burst doubles its reach when every item of the one before was rejected and no new
/// request came: the vehicle holds them all, and the requests it sent past them were lost
/// (ArduPilot asks again only after a second). Traced on the mock at 20 % loss, 1 000 items:
/// a vehicle that held 5 past the wanted item rejected the same 4-item burst for 1 s.
const BURST_DOUBLINGS: u32 = 2;

/// The share of item copies answered, of those the vehicle has worked through, below which
/// every item goes twice, back to back. ArduPilot takes items only in order and drops all after one it lacks, so each
/// loss costs the window behind it and two round trips; a second copy makes a loss of both 4 %
/// at 20 % loss each way, where one copy is lost 20 % of the time. On `examples/upload_sim`'s
/// ArduPilot rows at 20 % loss, 1 000 items, window 8 (median of 20 seeds): 0.18 s where one
/// copy took 0.62 s, mock-like 0.46 s from 0.83, over a 20 ms radio 13.4 s from 40 s, with
/// fewer items sent (3.4 an item from 4.0): the windows lost behind a lost item cost more
/// than the twins. 0.8 is 10 % loss each way; lossless (and at 5 %) every item goes once.
const TWIN_BELOW: f64 = 0.8;

/// ... and at or above which: on a link that loses most messages every item waits on
/// timeouts, twinned or not, and twins only add to what is lost. The share is measured against
/// a lower bound on the copies worked through, so it reads high where much is lost; over seeds
/// 0-11 of 100 items to the simulated ArduPilot, twins from 0.25 up sent a median 18.4 copies
/// an item at 60 % loss each way (10.5 without), from 0.4 up 9.5.
const TWIN_FLOOR: f64 = 0.4;

/// Copies worked through before their answers say whether to send twins: fewer say little.
const TWIN_AFTER: usize = 16;

/// Items past the wanted one a timeout sends at the spec's pace, at most (see
/// [`Upload::probe_after_timeout`]). Three left a vehicle that took four items unasked while
/// its requests were lost waiting for its own re-request: 24 sim uploads of 200 items through
/// `LinkModel::mock_like(0.2)` (a driver of `sim::run` not kept in the tree) took 4.5 s in all
/// to PX4 and 4.7 s to MAVSDK with three, 4.0 and 3.5 s with eight.
/// Reaching one further at every timeout rather than every second one took 2.7 s, but sent
/// 1.58 copies an item to a vehicle that stalls 20 ms every 40 messages (a stall looks like a
/// run of losses), and on a 57 600 baud radio each copy is 9 ms of air time. Only to a vehicle
/// that drops an item it does not want in silence; one that rejects it (ArduPilot, answering
/// INVALID_SEQUENCE) reaches [`PROBE_REACH_ANSWERED`].
const PROBE_REACH: u32 = 8;

/// ... and to any other vehicle, or one nothing is known of.
const PROBE_REACH_ANSWERED: u32 = 3;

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
    /// Why a pipelined upload went on one item at a time, if it did.
    pub fell_back: Option<String>,
    /// The vehicle had every item but its MISSION_ACK never came (lost, or the upload dropped
    /// at the end): what it holds is for a read-back to say (see [`Upload::settled_by_readback`]).
    pub unconfirmed: bool,
    /// Items sent twice back to back because the vehicle was seen to lose copies (see
    /// [`TWIN_BELOW`]); counted among the retries too.
    pub twins: u32,
}

/// How many items go ahead of the vehicle's requests, whether its rejections are read, and
/// whether a vehicle that does not take items ahead gets them one at a time instead.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pace {
    pub window: u16,
    pub fast_retransmit: bool,
    pub fall_back: bool,
}

impl Pace {
    /// The protocol as written: the item asked for, nothing ahead.
    pub fn spec() -> Self {
        Pace {
            window: 1,
            fast_retransmit: false,
            fall_back: false,
        }
    }

    /// `window` items in flight, and ArduPilot's INVALID_SEQUENCE answers read as losses.
    pub fn pipelined(window: u16) -> Self {
        Pace {
            window: window.max(1),
            fast_retransmit: true,
            fall_back: false,
        }
    }

    /// The pace `strategy` (as asked for, for this autopilot) means. Pipelining chosen for the
    /// autopilot (`auto`) falls back to the spec's pace on its own: on an ACK ERROR during the
    /// items, or when the wanted item is resent [`FALL_BACK_AFTER`] times unanswered while the
    /// vehicle is heard and it has never rejected an item.
    pub fn of(strategy: Strategy, asked: Strategy, timing: &Timing) -> Self {
        match strategy {
            Strategy::Pipelined => Pace {
                fall_back: asked == Strategy::Auto,
                ..Pace::pipelined(timing.upload_window)
            },
            _ => Pace::spec(),
        }
    }
}

/// Timer resends of one item, unanswered while the vehicle is heard, after which a pipelined
/// upload that may fall back goes on one item at a time, unless the vehicle has rejected an
/// item with INVALID_SEQUENCE. A vehicle that drops items sent ahead without a word (PX4,
/// MAVSDK behind an ArduPilot heartbeat) needs the spec pace's probes past the wanted item; one
/// that rejects them is ArduPilot, and its silence is only loss, which one item at a time makes
/// no shorter. (Without that rule, at 20 % loss each way a resend goes unanswered with
/// probability 0.36, six in a row 0.2 % of the time: most 1 000-item uploads fell back, to
/// 23-52 s from 3-7 s.) Six, with the timeout doubling, outlast ArduPilot's own re-request
/// after a second twice over.
const FALL_BACK_AFTER: u32 = 6;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// MISSION_COUNT sent, item 0 not yet asked for.
    Count,
    /// The vehicle answered the count as busy; it goes again at the deadline.
    Busy,
    Items,
    Done,
}

pub struct Upload {
    peer: Peer,
    items: Vec<MISSION_ITEM_INT_DATA>,
    timing: Timing,
    pace: Pace,
    rto: Rto,
    phase: Phase,
    /// The item last asked for in this attempt (the vehicle holds every one before).
    wanted: u16,
    /// The next item to send ahead of requests; items from `wanted + 1` to it went out since
    /// the last go-back.
    next: u16,
    /// One past the furthest item sent in this attempt.
    sent_end: u16,
    /// When each item last went out, and whether it went more than once (Karn: a round trip
    /// is timed only from an item sent once).
    sent_at: Vec<Option<Duration>>,
    resent: Vec<bool>,
    /// When the count last went out, and its copies in this round.
    count_sent_at: Duration,
    count_copies: u32,
    /// When the timer last resent the wanted item (to tell a spurious timeout).
    timer_resent_at: Option<Duration>,
    /// The number of the latest copy sent with nothing else in flight to answer (see
    /// [`Upload::on_rejection`]).
    lone_copy: Option<usize>,
    /// The items after a held one went again: their rejections are expected until the vehicle
    /// asks for one or the timer fires (see [`Upload::send_past_held`]).
    burst: bool,
    /// The items the latest burst sent and the rejections it drew, and how far the next one
    /// reaches (see [`Upload::send_past_held`]); all three start again when the vehicle asks
    /// for an item it had not asked for before.
    burst_sent: u16,
    burst_rejected: u16,
    burst_reach: u16,
    /// Every copy sent in this attempt, by seq, in order (copies are numbered from 1), and the
    /// number of each item's latest copy.
    copy_log: Vec<u16>,
    latest_copy: Vec<usize>,
    /// Answers to items in this attempt (requests, ACKs, rejections), and the share of copies
    /// answered as last measured (see [`Upload::twinned`]).
    answers: usize,
    answered_share: Option<f64>,
    twins: u32,
    /// A lower bound on the number of the copy the vehicle last took, and its rejections
    /// since (see [`Upload::on_rejection`]).
    pin: usize,
    rejections: usize,
    last_progress: Duration,
    deadline: Duration,
    retries: u32,
    restarts: u32,
    reboots: Vec<u16>,
    busy_retries: u32,
    no_space_retried: bool,
    /// Timer resends since the vehicle last sent a mission message.
    unanswered: u32,
    /// Timeouts since the vehicle last asked for a new item that did not double the timeout,
    /// the vehicle having answered since the resend before.
    answered_timeouts: u32,
    /// The vehicle has answered an item it did not want with INVALID_SEQUENCE (ArduPilot's
    /// `MissionItemProtocol::handle_mission_item`): its silence is loss, not items ignored.
    answers_rejections: bool,
    heard: Heard,
    last_answer: Option<Duration>,
    fell_back: Option<String>,
    /// The vehicle answered a copy of the last item with ERROR: it is no longer receiving.
    doubt: bool,
    /// End in doubt after the last item rather than start again (see
    /// [`Upload::settled_by_readback`]).
    settle: bool,
    /// The vehicle's autopilot, when known (see [`Upload::for_autopilot`]).
    autopilot: Option<Autopilot>,
    result: Option<Result<UploadReport, LinkError>>,
}

impl Upload {
    /// An upload of `items` (numbered 0, 1, 2 … in order) to `peer`.
    pub fn new(
        peer: Peer,
        items: &[MISSION_ITEM_INT_DATA],
        timing: Timing,
        pace: Pace,
    ) -> Result<Self, LinkError> {
        let items = addressed_items(peer, items)?;
        let n = items.len();
        Ok(Upload {
            peer,
            items,
            timing,
            pace,
            // The spec's pace doubles the timeout from the first resend: every copy is one more
            // message for the vehicle to take or reject.
            rto: if pace.fast_retransmit {
                Rto::new(timing)
            } else {
                Rto::doubling(timing)
            },
            phase: Phase::Count,
            wanted: 0,
            next: 0,
            sent_end: 0,
            sent_at: vec![None; n],
            resent: vec![false; n],
            count_sent_at: Duration::ZERO,
            count_copies: 0,
            timer_resent_at: None,
            lone_copy: None,
            burst: false,
            burst_sent: 0,
            burst_rejected: 0,
            burst_reach: BURST,
            copy_log: Vec::new(),
            latest_copy: vec![0; n],
            answers: 0,
            answered_share: None,
            twins: 0,
            pin: 0,
            rejections: 0,
            last_progress: Duration::ZERO,
            deadline: Duration::ZERO,
            retries: 0,
            restarts: 0,
            reboots: Vec::new(),
            busy_retries: 0,
            no_space_retried: false,
            unanswered: 0,
            answered_timeouts: 0,
            answers_rejections: false,
            heard: Heard::default(),
            last_answer: None,
            fell_back: None,
            doubt: false,
            settle: false,
            autopilot: None,
            result: None,
        })
    }

    /// What the vehicle's autopilot is known to do that changes how an upload is best sent.
    ///
    /// A vehicle that sends nothing for a count while it receives an upload (MAVSDK's
    /// `ReceiveIncomingMission`, a "busy" callback to its app) gets item 0 with every count
    /// the timer sends: a lost first request otherwise costs the vehicle's own re-request timer
    /// (MAVSDK's 0.5 s); the vehicle takes the item if it waits for it, drops it otherwise, and
    /// asks for item 1. Not for a one-item mission, whose item 0 is the last, and never to a
    /// vehicle that answers an item outside an upload with an ERROR (PX4).
    ///
    /// A vehicle that answers nothing to an item once its upload is over (MAVSDK sends its
    /// ACCEPTED once and "does not wait on anything coming back after this") shows a lost final
    /// ACK only by silence: with [`Upload::settled_by_readback`] the upload ends in doubt after
    /// [`UNANSWERED_RESENDS`] unanswered copies of the last item, without waiting to hear the
    /// vehicle first (its next heartbeat, up to a second away: a fifth of the uploads to
    /// MAVSDK at 20 % loss waited it).
    ///
    /// A vehicle that does not refuse a copy of the last item once it finished (PX4 answers
    /// ACCEPTED again, MAVSDK nothing; ArduPilot ERROR) gets the last item in a run of items
    /// sent ahead of their requests too: when the request for it was lost, only the vehicle's
    /// own re-request would end the wait (0.4 s in the sim at 20 % loss).
    ///
    /// Without it the upload assumes none of this (what ArduPilot needs).
    pub fn for_autopilot(mut self, autopilot: Autopilot) -> Self {
        self.autopilot = Some(autopilot);
        self
    }

    /// Item 0 goes with every count the timer sends.
    fn first_unasked(&self) -> bool {
        self.autopilot
            .is_some_and(|a| !a.answers_count_while_receiving())
    }

    /// The vehicle answers nothing to an item once the upload is over.
    fn quiet_after_upload(&self) -> bool {
        self.autopilot
            .is_some_and(|a| !a.answers_items_after_upload())
    }

    /// The vehicle drops an item it does not want in silence: the last item may go in a run
    /// of items ahead of their requests, and a timeout reaches [`PROBE_REACH`] items further.
    fn drops_unwanted(&self) -> bool {
        self.autopilot.is_some_and(|a| !a.refuses_unwanted_items())
    }

    /// When the last item went and the vehicle then falls silent or answers it ERROR (ArduPilot,
    /// no longer receiving), end with [`UploadReport::unconfirmed`] instead of starting again:
    /// the final ACK is lost one time in five at 20 % loss, and starting again costs the whole
    /// upload (and the same odds at its end), where a read-back of what the vehicle holds
    /// costs a download and settles it. The caller reads back.
    pub fn settled_by_readback(mut self) -> Self {
        self.settle = true;
        self
    }

    /// Go on one item at a time (see [`Pace::of`]).
    fn fall_back(&mut self, now: Duration, why: String, out: &mut Vec<MavMessage>) {
        tracing::info!(
            system = self.peer.system,
            "upload goes on one item at a time: {why}"
        );
        self.pace = Pace::spec();
        self.fell_back = Some(why);
        self.resend_wanted(now, true, out);
    }

    fn count(&self) -> u16 {
        // Checked in `new`.
        self.items.len() as u16
    }

    fn send_count(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.phase = Phase::Count;
        self.wanted = 0;
        self.next = 0;
        self.sent_end = 0;
        self.sent_at.iter_mut().for_each(|t| *t = None);
        self.resent.iter_mut().for_each(|r| *r = false);
        self.copy_log.clear();
        self.latest_copy.iter_mut().for_each(|c| *c = 0);
        self.pin = 0;
        self.rejections = 0;
        self.answers = 0;
        self.lone_copy = None;
        self.burst = false;
        self.reset_burst();
        self.unanswered = 0;
        self.answered_timeouts = 0;
        if self.count_copies > 0 {
            self.retries += 1;
        }
        self.count_copies += 1;
        self.count_sent_at = now;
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
        if self.sent_at[i].is_some() {
            self.resent[i] = true;
            self.retries += 1;
        }
        self.push_copy(seq, out);
        self.sent_at[i] = Some(now);
        self.sent_end = self.sent_end.max(seq + 1);
    }

    /// `seq`, and on a lossy link a second copy right behind it (see [`TWIN_BELOW`]); never the
    /// last item twice, whose copy after the vehicle finished it answers ERROR. The second copy
    /// is no resend for the round-trip timer: the two left together.
    fn send_item_twinned(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        self.send_item(now, seq, out);
        if seq + 1 < self.count() && self.twinned() {
            self.retries += 1;
            self.twins += 1;
            self.push_copy(seq, out);
        }
    }

    /// A copy of `seq` out, numbered in the copy log.
    fn push_copy(&mut self, seq: u16, out: &mut Vec<MavMessage>) {
        let i = usize::from(seq);
        out.push(MavMessage::MISSION_ITEM_INT(self.items[i].clone()));
        self.copy_log.push(seq);
        self.latest_copy[i] = self.copy_log.len();
    }

    /// Whether ArduPilot, which answers every copy it gets, in the order sent, answered fewer
    /// than [`TWIN_BELOW`] (and at least [`TWIN_FLOOR`]) of the copies it has worked through,
    /// as last measured.
    ///
    /// Not at the spec's pace: twins there (PX4 and MAVSDK drop the second copy in silence)
    /// sent 2.2 copies an item where one sent 2.0, for no time measured (20 read-backs at 20 %
    /// loss, two runs each: PX4 0.52 and 0.63 s against 0.62 and 0.63 s, MAVSDK 1.37 and 1.09
    /// s against 1.18 and 1.07 s, `bench/vehicles_bench.py --sortie` on a build with and one
    /// without; in the sim, 24 uploads took longer with them). A lost
    /// request, which no copy of ours makes up for, is as likely as a lost item.
    fn twinned(&self) -> bool {
        self.pace.fast_retransmit
            && self
                .answered_share
                .is_some_and(|s| (TWIN_FLOOR..TWIN_BELOW).contains(&s))
    }

    /// On a request, the copies before the pin are those the vehicle has worked through (it
    /// took the one at the pin), and the answers so far answer those: their share is how much
    /// of the link delivers both ways. Measured so, a vehicle that pauses is not a lossy link
    /// (it answers late, not less: counted against the copies sent a timeout ago,
    /// `examples/upload_sim`'s stalling row went from 1.4 to 1.8 copies an item), and twins
    /// do not hide the loss they make up for (counted from go-backs, twinning stopped itself).
    fn measure_answers(&mut self) {
        if self.pace.fast_retransmit && self.pin >= TWIN_AFTER {
            let was = self.twinned();
            self.answered_share = Some(self.answers as f64 / self.pin as f64);
            if was != self.twinned() {
                tracing::debug!(
                    share = self.answered_share,
                    item = self.wanted,
                    "{}",
                    if was {
                        "items go once again"
                    } else {
                        "items go twice: the link loses copies"
                    }
                );
            }
        }
    }

    /// Send the items after `next` up to the window past the wanted one.
    fn fill(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let end = self
            .wanted
            .saturating_add(self.pace.window)
            .min(self.count());
        self.next = self.next.max(self.wanted + 1);
        while self.next < end {
            let seq = self.next;
            self.send_item_twinned(now, seq, out);
            self.next += 1;
        }
        self.arm();
    }

    /// The timer waits for an answer to the latest copy of the wanted item, and at least a
    /// timeout after the vehicle last took an item: one working through a queue of items asks
    /// for each long after it went out.
    fn arm(&mut self) {
        if let Some(t) = self.sent_at[usize::from(self.wanted)] {
            self.deadline = t.max(self.last_progress) + self.rto.current();
        }
    }

    /// The wanted item again. With `go_back` (the vehicle showed it lacks the item: it asked
    /// again, or rejected the items after it) it discarded what came after, which goes again
    /// when it asks for the next. Without (the timer: the vehicle may only be slow, and hold
    /// the items after in its queue) only this item goes.
    fn resend_wanted(&mut self, now: Duration, go_back: bool, out: &mut Vec<MavMessage>) {
        let w = self.wanted;
        if go_back {
            self.send_item_twinned(now, w, out);
            self.next = w + 1;
        } else {
            self.send_item(now, w, out);
        }
        self.arm();
    }

    /// The vehicle holds the item before `from` (it rejected our latest copy of it, an item it
    /// was asked for or after: its requests since were lost). The items from `from` go, at most
    /// `most`, none beyond those already sent but the next new one, nor beyond the window or
    /// `most` past the wanted item, whichever is further. The
    /// vehicle takes them from the one it wants and asks past them, and rejects those it holds.
    /// A single item is a probe, whose rejection is read in turn. When the rejected copy went
    /// alone the holding is sure, and a burst goes ([`Upload::next_burst`]): a probe walking the
    /// items it holds
    /// costs a round trip each, and a timeout whenever one of the two messages is lost (a third
    /// of the time at 20 % loss each way); on `examples/upload_sim`'s mock-like ArduPilot at
    /// 20 % loss that walk took up to 31 s for 200 items, the burst 1.1 s.
    fn send_past_held(&mut self, from: u16, most: u16, now: Duration, out: &mut Vec<MavMessage>) {
        let end = self
            .sent_end
            .min(self.wanted.saturating_add(self.pace.window.max(most)))
            .min(from.saturating_add(most))
            .max(from + 1);
        let end = self.ahead_end(from, end);
        for seq in from..end {
            self.send_item(now, seq, out);
        }
        self.next = self.next.max(end);
        self.lone_copy = (end == from + 1).then_some(self.copy_log.len());
        self.burst = end > from + 1;
        if self.burst {
            self.burst_sent = end - from;
            self.burst_rejected = 0;
        }
    }

    /// How many items the burst about to go sends: [`BURST`], or twice the burst before when
    /// the vehicle rejected every item of it, up to [`BURST_DOUBLINGS`] times. A burst whose
    /// first item was lost draws one rejection fewer than it sent, and the next is as long.
    fn next_burst(&mut self) -> u16 {
        let all_held = self.burst_sent > 0 && self.burst_rejected >= self.burst_sent;
        self.burst_reach = if all_held {
            (self.burst_reach * 2).min(BURST << BURST_DOUBLINGS)
        } else {
            BURST
        };
        self.burst_reach
    }

    fn reset_burst(&mut self) {
        self.burst_sent = 0;
        self.burst_rejected = 0;
        self.burst_reach = BURST;
    }

    /// Where a run of items sent ahead of their requests from `first` stops, short of `end`:
    /// the last item goes only as the run's only one. A copy of it that reaches a vehicle that
    /// finished is answered ERROR by ArduPilot, and the upload starts again.
    /// Not to a vehicle known to answer such a copy otherwise (see [`Upload::for_autopilot`]).
    fn ahead_end(&self, first: u16, end: u16) -> u16 {
        let count = self.count();
        let end = end.min(count);
        if end == count && end > first + 1 && !self.drops_unwanted() {
            end - 1
        } else {
            end
        }
    }

    /// One item at a time, a timeout may be a lost request rather than a lost item: the vehicle
    /// took the wanted item and asked for the next, and PX4 and MAVSDK ignore the copy of the
    /// item they already hold, asking again only on their own timers (250 ms, 0.5 s: MAVSDK
    /// five times, then it gives up). So the item after goes too: every vehicle side takes an
    /// item whose seq is the one it wants next, asked for or not, and drops the other in
    /// silence (PX4, MAVSDK) or with INVALID_SEQUENCE (ArduPilot). Every second timeout in a
    /// row reaches one item further (up to [`PROBE_REACH`] on a vehicle that drops unwanted
    /// items in silence, [`PROBE_REACH_ANSWERED`] on others, and never past one after the
    /// furthest sent, the most the vehicle can want): when two requests in a row are lost PX4
    /// and MAVSDK ignore both copies in silence, and only their own re-request ended the wait
    /// (a PX4 mock at 20 % loss sat 0.5 s on one item, eight timeouts doubling).
    fn probe_after_timeout(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.pace.window != 1 {
            return;
        }
        let most = if self.drops_unwanted() {
            PROBE_REACH
        } else {
            PROBE_REACH_ANSWERED
        };
        let reach = self.unanswered.div_ceil(2).clamp(1, most) as u16;
        let first = self.wanted + 1;
        let end = self.ahead_end(
            first,
            self.wanted.saturating_add(reach).min(self.sent_end) + 1,
        );
        for seq in first..end {
            self.send_item(now, seq, out);
        }
        self.next = self.next.max(end);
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
        if seq >= count {
            let e = LinkError::Protocol(format!(
                "the vehicle requested item {seq} of a {count}-item mission"
            ));
            return self.fail(e, true, out);
        }
        match self.phase {
            Phase::Count | Phase::Busy if seq == 0 => {
                // Timed from the latest count: if the answer was to an earlier one the sample is
                // short, which only makes the next resend early.
                if self.count_copies == 1 {
                    self.rto.sample(now - self.count_sent_at);
                }
                self.phase = Phase::Items;
                self.take(now, 0, out);
            }
            // Item 0, sent with a count on the timer, was taken.
            Phase::Count if seq == 1 && self.first_unasked() && self.sent_at[0].is_some() => {
                self.phase = Phase::Items;
                self.take(now, 1, out);
            }
            Phase::Items if seq > self.wanted && seq <= self.sent_end => {
                let before = usize::from(seq - 1);
                if let (Some(t), false) = (self.sent_at[before], self.resent[before]) {
                    self.rto.sample(now - t);
                }
                // The next item asked for sooner than the timer's copy could have been answered:
                // the answer was to the copy before, and the vehicle only slow.
                let timer_copy = self.timer_resent_at.take();
                if timer_copy.is_some_and(|t| now - t < self.rto.shortest()) {
                    self.rto.spurious_timeout();
                }
                self.take(now, seq, out);
            }
            // The vehicle asked again: it lacks the item. If our latest copy left less than a
            // round trip ago the request was sent before that copy could arrive.
            Phase::Items
                if seq == self.wanted
                    && self.sent_at[usize::from(seq)]
                        .is_none_or(|t| now - t >= self.rto.smoothed()) =>
            {
                self.resend_wanted(now, true, out);
            }
            // Older requests, re-requests our latest copy may still answer, and requests of an
            // attempt before this one.
            _ => {}
        }
    }

    /// The vehicle asked for `seq` for the first time: it holds every item before.
    fn take(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        self.advance_pin(self.wanted, seq);
        self.measure_answers();
        self.burst = false;
        self.reset_burst();
        self.answered_timeouts = 0;
        self.wanted = seq;
        self.last_progress = now;
        self.rto.reset_backoff();
        // The copy of `seq` went out before the latest copy of the item before, and the request
        // came late enough to answer that later copy: the vehicle took it, and had discarded
        // `seq` (and what followed) on the way, wanting the item before. Go back.
        let discarded = seq.checked_sub(1).is_some_and(|p| {
            match (self.sent_at[usize::from(p)], self.sent_at[usize::from(seq)]) {
                (Some(tp), Some(ts)) => tp > ts && now - tp >= self.rto.shortest(),
                _ => false,
            }
        });
        if self.sent_at[usize::from(seq)].is_none() || self.next <= seq || discarded {
            self.next = seq;
        }
        if self.next == seq {
            self.send_item_twinned(now, seq, out);
            self.next = seq + 1;
        }
        self.fill(now, out);
    }

    /// The vehicle took items `from .. to` (it asks for `to`): move the pin to the earliest
    /// copy it can have taken `to - 1` from. Before it took `from` it rejected as many copies
    /// after the pin as it answered so; then it took the items in order, each from the first
    /// copy of it after the one before.
    fn advance_pin(&mut self, from: u16, to: u16) {
        let mut at = self.pin + self.rejections;
        for item in from..to {
            match self
                .copy_log
                .get(at..)
                .and_then(|rest| rest.iter().position(|&c| c == item))
            {
                Some(i) => at += i + 1,
                // Cannot be; the pin staying only asks for more evidence before a go-back.
                None => return,
            }
        }
        self.pin = at;
        self.rejections = 0;
    }

    /// An INVALID_SEQUENCE: the vehicle got an item it does not want now. It answers our copies
    /// in the order we sent them, so its n-th rejection since it took the copy at the pin is of
    /// a copy numbered at least pin + n. Once that is past the latest copy of the wanted item
    /// (by [`FAST_RETRANSMIT`], against duplicated datagrams), it went past that copy without
    /// taking it: the copy was lost, and the wanted item goes again with the items after (TCP's
    /// fast retransmit). Rejections of copies sent before are expected: the items after a loss,
    /// the timer's copies of an item a slow vehicle already held.
    fn on_rejection(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if !self.pace.fast_retransmit || self.phase != Phase::Items {
            return;
        }
        self.rejections += 1;
        self.answers_rejections = true;
        if self.burst {
            self.burst_rejected = self.burst_rejected.saturating_add(1);
            // The items sent again after a held one draw rejections up to the one the vehicle
            // wants, which it takes and asks past. (Counting them to go on when all are
            // rejected misreads a stalled vehicle's queue: 1.9 copies an item lossless in
            // `examples/upload_sim`'s mock-like row, from 1.4.)
            return;
        }
        let latest = self.latest_copy[usize::from(self.wanted)];
        let count = self.count();
        // Our latest copy rejected, and it was of the wanted item or one after: the vehicle
        // holds that item, and its requests after were lost (ArduPilot asks again only after a
        // second). The next item goes, as a probe: the vehicle's request, when it takes one,
        // says where it is (the wanted item stays as it last said). The rejection is of the
        // latest copy when the count says so, or when it comes a round trip after that copy
        // left (the count is a lower bound: a lost copy draws no rejection).
        let last = self.copy_log.len();
        let latest_left = self
            .copy_log
            .last()
            .and_then(|&h| self.sent_at[usize::from(h)]);
        // By time only when the copy before left long enough ago for its own answer to be in:
        // the copies of a window leave together, and the first rejection of any of them comes a
        // round trip after the latest (read so, a lost item drew a probe past the window for
        // each rejection of the items after it: 3.8 copies an item in `examples/upload_sim`'s
        // 20 % ArduPilot row).
        let before_left = last
            .checked_sub(2)
            .and_then(|i| self.sent_at[usize::from(self.copy_log[i])]);
        let stands_apart = before_left.is_none_or(|t| now - t >= self.rto.current());
        // A copy sent alone (the timer's, which went once every answer to the copies before
        // had had a timeout to come back, or a probe sent on the rejection of one) is the one
        // a rejection answers while it is the latest.
        let lone = self.lone_copy == Some(last);
        let of_latest = self.pin + self.rejections >= last
            || lone
            || (stands_apart && latest_left.is_some_and(|t| self.rto.answerable(now - t)));
        if let Some(&held) = self.copy_log.last()
            && held >= self.wanted
            && held + 1 < count
            && of_latest
        {
            tracing::debug!(t = now.as_secs_f64(), wanted = self.wanted, held, "probe");
            let most = if lone { self.next_burst() } else { 1 };
            return self.send_past_held(held + 1, most, now, out);
        }
        if self.pin + self.rejections >= latest + FAST_RETRANSMIT {
            tracing::debug!(
                t = now.as_secs_f64(),
                wanted = self.wanted,
                "fast retransmit"
            );
            self.resend_wanted(now, true, out);
        }
    }

    fn finished(&mut self, opaque_id: u32, unconfirmed: bool) {
        self.phase = Phase::Done;
        self.result = Some(Ok(UploadReport {
            items: self.items.len(),
            retries: self.retries,
            restarts: self.restarts,
            reboots: std::mem::take(&mut self.reboots),
            opaque_id,
            fell_back: self.fell_back.take(),
            unconfirmed,
            twins: self.twins,
        }));
    }

    /// Every item went, the vehicle asked for the last (or, at the spec's pace, may have taken
    /// it unasked), and no MISSION_ACK came.
    fn last_went(&self) -> bool {
        match self.pace.window {
            1 => self.sent_end == self.count(),
            _ => self.wanted + 1 == self.count(),
        }
    }

    fn unconfirmed(&mut self) {
        tracing::debug!(
            system = self.peer.system,
            "no MISSION_ACK after the last item: the read-back decides"
        );
        self.finished(0, true);
    }

    fn on_ack(&mut self, now: Duration, a: &MISSION_ACK_DATA, out: &mut Vec<MavMessage>) {
        use MavMissionResult::*;
        let count = self.count();
        let last_sent = self.phase == Phase::Items && self.sent_end == count && count > 0;
        match a.mavtype {
            MAV_MISSION_ACCEPTED if last_sent || (count == 0 && self.phase == Phase::Count) => {
                self.finished(a.opaque_id, false)
            }
            // Stale (an attempt before, duplicated).
            MAV_MISSION_ACCEPTED => {}
            MAV_MISSION_INVALID_SEQUENCE => self.on_rejection(now, out),
            MAV_MISSION_ERROR if last_sent => {
                // ArduPilot's answer to a copy of the last item once it is no longer receiving:
                // it finished (its ACCEPTED on the way, or lost) or dropped the upload. Wait a
                // timeout for the ACCEPTED, then start again rather than guess.
                self.doubt = true;
                self.deadline = self.deadline.min(now + self.rto.current());
            }
            // After a restart, sooner after the count than its answer could come: an answer to
            // an item of the attempt before (ArduPilot's ERROR for an item outside an upload).
            MAV_MISSION_ERROR | MAV_MISSION_NO_SPACE
                if self.phase == Phase::Count
                    && self.restarts > 0
                    && now - self.count_sent_at < self.rto.shortest() / 2 => {}
            MAV_MISSION_ERROR | MAV_MISSION_NO_SPACE if self.phase == Phase::Busy => {}
            MAV_MISSION_ERROR | MAV_MISSION_NO_SPACE if self.phase == Phase::Count => {
                self.on_busy(now, a.mavtype, out)
            }
            // Not a refusal of the mission (that names a field, the frame or the space): a
            // vehicle that does not take items sent ahead of its requests.
            MAV_MISSION_ERROR if self.phase == Phase::Items && self.pace.fall_back => {
                let why = format!("it answered item {} with MAV_MISSION_ERROR", self.wanted);
                self.fall_back(now, why, out)
            }
            MAV_MISSION_DENIED => self.fail(LinkError::Denied, false, out),
            MAV_MISSION_OPERATION_CANCELLED => {
                let during = match self.phase {
                    Phase::Items => format!("item {} of {count}", self.wanted),
                    _ => "the mission count".to_owned(),
                };
                self.fail(LinkError::Cancelled { during }, false, out)
            }
            result => {
                let what = match self.phase {
                    Phase::Items => format!("item {} of {count}", self.wanted),
                    _ => format!("the mission count ({count} items)"),
                };
                self.fail(LinkError::Nack { what, result }, true, out)
            }
        }
    }

    /// The count was refused as busy: try again after the spec's timeout.
    fn on_busy(&mut self, now: Duration, result: MavMissionResult, out: &mut Vec<MavMessage>) {
        let count = self.count();
        let no_space = result == MavMissionResult::MAV_MISSION_NO_SPACE;
        let again = if no_space {
            !std::mem::replace(&mut self.no_space_retried, true)
        } else {
            self.busy_retries < self.timing.retries
        };
        if !again {
            let e = if no_space {
                LinkError::NoSpace { count }
            } else {
                LinkError::Nack {
                    what: format!(
                        "the mission count ({count} items), as busy, {} times",
                        self.busy_retries + 1
                    ),
                    result,
                }
            };
            return self.fail(e, false, out);
        }
        if !no_space {
            self.busy_retries += 1;
        }
        self.phase = Phase::Busy;
        // Busy is not progress, but it is an answer: the give-up bound starts again.
        self.last_progress = now;
        self.deadline = now + self.timing.timeout;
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
        self.last_progress = now;
        self.count_copies = 0;
        self.rto.reset_backoff();
        self.send_count(now, out);
        self.retries += 1;
    }

    fn on_reboot(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let at = match self.phase {
            Phase::Items => self.wanted,
            _ => 0,
        };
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
        self.no_space_retried = false;
        self.busy_retries = 0;
        self.restarts += 1;
        self.last_progress = now;
        self.count_copies = 0;
        self.rto.reset_backoff();
        self.send_count(now, out);
    }

    /// Whether the vehicle, still heard, has no upload going any more. A vehicle that has one
    /// asks again on its own timer (PX4 every 250 ms, MAVSDK every 0.5 s, ArduPilot every
    /// second), so two timeouts of silence mean it dropped it (MAVSDK gives up after 2.5 s).
    /// Once the last item went, a vehicle that finished and whose ACK was lost asks for
    /// nothing: a few resends unanswered say so sooner.
    fn dropped(&self, now: Duration) -> bool {
        if self.settle
            && self.quiet_after_upload()
            && self.last_went()
            && self.unanswered >= UNANSWERED_RESENDS
        {
            return true;
        }
        let Some(heard) = self.heard.at() else {
            return false;
        };
        let answered = self.last_answer.unwrap_or(self.last_progress);
        if heard <= answered {
            return false;
        }
        // At the spec's pace, once the last item went the vehicle may have taken it and those
        // before while their requests were lost (a timeout sends a few items past the wanted
        // one). Pipelined, the last item goes long before the vehicle gets to it.
        if self.last_went() {
            self.unanswered >= UNANSWERED_RESENDS
        } else {
            now - answered >= self.timing.timeout * 2
        }
    }

    fn give_up(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let count = self.count();
        let step = match self.phase {
            Phase::Items if self.wanted + 1 == count => {
                format!("no MISSION_ACK after the last of {count} items")
            }
            Phase::Items => format!("item {} of {count} was never requested", self.wanted + 1),
            _ => format!("MISSION_COUNT ({count} items) was never answered"),
        };
        let heard = self.heard.at();
        let step = match (heard, self.last_answer) {
            (_, Some(a)) if a > self.last_progress => {
                format!("{step}; the vehicle still answers but rejects every item it is sent")
            }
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
    }
}

impl Transfer for Upload {
    type Output = UploadReport;

    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        tracing::debug!(t = now.as_secs_f64(), items = self.count(), pace = ?self.pace, "upload starts");
        self.last_progress = now;
        self.send_count(now, out);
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
        let request = match msg {
            MavMessage::MISSION_REQUEST_INT(r)
                if for_us(r.target_system, r.target_component) && is_mission(r.mission_type) =>
            {
                Some(r.seq)
            }
            MavMessage::MISSION_REQUEST(r)
                if for_us(r.target_system, r.target_component) && is_mission(r.mission_type) =>
            {
                Some(r.seq)
            }
            _ => None,
        };
        if self.phase == Phase::Items
            && (request.is_some() || matches!(msg, MavMessage::MISSION_ACK(_)))
        {
            self.answers += 1;
        }
        if let Some(seq) = request {
            self.last_answer = Some(now);
            self.unanswered = 0;
            return self.on_request(now, seq, out);
        }
        if let MavMessage::MISSION_ACK(a) = msg
            && for_us(a.target_system, a.target_component)
            && is_mission(a.mission_type)
        {
            self.last_answer = Some(now);
            self.unanswered = 0;
            self.on_ack(now, a, out);
        }
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.phase == Phase::Done || now < Transfer::deadline(self) {
            return;
        }
        if now.saturating_sub(self.last_progress) >= self.timing.give_up_after() {
            return self.give_up(now, out);
        }
        match self.phase {
            Phase::Busy => {
                self.count_copies = 0;
                self.retries += 1;
                self.send_count(now, out);
            }
            Phase::Count => {
                self.rto.back_off();
                self.send_count(now, out);
                if self.first_unasked() && self.count() > 1 {
                    self.send_item(now, 0, out);
                }
            }
            Phase::Items => {
                let doubt = std::mem::take(&mut self.doubt);
                if doubt || self.dropped(now) {
                    if self.settle && (doubt || self.last_went()) {
                        return self.unconfirmed();
                    }
                    return self.restart(now, out);
                }
                // ArduPilot answered since the last resend (rejections of a burst or of the
                // timer's copy): the link and the vehicle keep up, and the copy it wants was
                // lost or not among them. A doubled timeout would only wait longer for the next
                // try (traced through the lossy relay at 20 %: 52, 104 ... 833 ms on one item
                // while every copy drew an answer). A few such rounds at the same timeout; then
                // it doubles again, or a link losing most messages is flooded (32.9 copies an
                // item at 60 % loss).
                let answered = self.unanswered == 0;
                self.unanswered += 1;
                if self.pace.fast_retransmit
                    && answered
                    && self.answered_timeouts < ANSWERED_TIMEOUTS
                {
                    self.answered_timeouts += 1;
                } else {
                    self.rto.back_off();
                }
                tracing::debug!(t = now.as_secs_f64(), wanted = self.wanted, rto = ?self.rto.current(), "timer resend");
                self.timer_resent_at = Some(now);
                self.burst = false;
                let heard = self.heard.at().is_some_and(|h| h > self.last_progress);
                if self.pace.fall_back
                    && !self.answers_rejections
                    && self.unanswered >= FALL_BACK_AFTER
                    && heard
                {
                    let why = format!(
                        "item {} resent {} times unanswered while the vehicle is heard",
                        self.wanted, self.unanswered
                    );
                    return self.fall_back(now, why, out);
                }
                self.resend_wanted(now, false, out);
                self.lone_copy = Some(self.copy_log.len());
                self.probe_after_timeout(now, out);
            }
            Phase::Done => {}
        }
    }

    /// The timer, and never later than the give-up bound (a timeout backed off to 1.5 s would
    /// otherwise find the bound passed by most of a second).
    fn deadline(&self) -> Duration {
        match self.phase {
            Phase::Done => self.deadline,
            _ => self
                .deadline
                .min(self.last_progress + self.timing.give_up_after()),
        }
    }

    fn poll(&mut self) -> Status<UploadReport> {
        Status::take(&mut self.result)
    }

    fn progress(&self) -> Progress {
        let total = self.items.len();
        let done = match self.phase {
            Phase::Done => total,
            Phase::Items => usize::from(self.wanted),
            _ => 0,
        };
        Progress { done, total }
    }

    fn retries(&self) -> u32 {
        self.retries
    }
}

#[cfg(test)]
mod tests;
