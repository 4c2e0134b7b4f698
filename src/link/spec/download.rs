//! Download as the protocol is written: MISSION_REQUEST_LIST, MISSION_COUNT back, then one
//! MISSION_REQUEST_INT at a time, in order, each sent once the item before has arrived, and
//! MISSION_ACK ACCEPTED at the end.
//!
//! Why in order and one at a time: PX4 serves a download strictly in sequence and aborts it
//! (MISSION_ACK ERROR, "Req. WP was unexpected") on a request for anything but the next item or
//! a repeat of the last one (`MavlinkMissionManager::handle_mission_request_both`); MAVSDK's
//! vehicle side ignores a request for a later item ("sequence incorrect") and goes back to an
//! earlier one if asked (`MavlinkMissionTransferServer::SendOutgoingMission::
//! process_mission_request_int`).
//!
//! What the spec leaves open, and how it is read here:
//! - **Re-requests.** Only the wanted item is asked for again, after the retransmit timeout
//!   measured on the link (doubling after the first two unanswered resends, never past the
//!   spec's 250 ms for items; an item that arrives sooner after a re-request than any round
//!   trip answered the request before, and raises the timeout's floor as the upload's does).
//! - **Aborted passes.** MAVSDK gives up silently on the sixth request of one item (its
//!   retries, five sends), and PX4 aborts on a stale request that a link duplicated and
//!   delayed. Either way the vehicle no longer answers: the download starts a new pass (a
//!   MISSION_ACK OPERATION_CANCELLED to end what the vehicle may still hold open, then
//!   MISSION_REQUEST_LIST) and walks the items from 0 again, as both vehicles require, keeping
//!   what arrived. A pass is taken as aborted on an ERROR answer, or when the wanted item was
//!   asked for [`PASS_REQUESTS`] times without an answer while the vehicle is heard (fewer on a
//!   vehicle known to stop after a few sends of one item, [`PASS_REQUESTS_BUDGETED`]).
//! - **An item the vehicle resends unasked** (MAVSDK moves its cursor back to any older
//!   request, so a stale request that a link delayed makes it send an earlier item and wait
//!   for the one after): on a vehicle that does so (see
//!   [`Autopilot::goes_back_on_older_requests`]) the next request is for the item after it.
//! - **A lost count.** MAVSDK serves one download at a time and answers a second list request
//!   with nothing, sending its count again only on its own 0.5 s timer
//!   ([`Autopilot::answers_list_while_serving`]): the timer's resend is a MISSION_ACK
//!   OPERATION_CANCELLED, which ends whatever MAVSDK serves, and half a timeout later the list
//!   request; a count in between answers the request before and is not taken.
//! - **Only answers to our requests.** A count is taken only in answer to a list request; an
//!   item only if it is the one wanted (or, as above, moves the cursor). A MISSION_ACK ERROR
//!   before the count, or from ArduPilot at any time, is stale — ArduPilot's answer to a late
//!   copy of an item of the upload just before — and is ignored; other refusals of the list
//!   request (DENIED while the vehicle receives an upload) are asked again on the timer, and
//!   refusals of several requests in a row end the download.
//! - **The final ACK** goes [`FINAL_ACKS`](crate::link::download::FINAL_ACKS) times: PX4 stays busy for 5 s after a download
//!   unless it gets one, and then refuses a clear or an upload.

use crate::link::LinkError;
use crate::link::autopilot::Autopilot;
use crate::link::download::{self, Answer, Phase};
use crate::link::transfer::{Heard, Peer, Progress, Rto, Status, Timing, Transfer, ack, from_peer};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA, MavMessage,
    MavMissionResult, MavMissionType,
};
use std::time::Duration;

/// Requests of one item without an answer, the vehicle still heard, before a new pass. MAVSDK
/// gives up silently on the sixth that reaches it, and silence is all that shows it; a pass
/// started for nothing walks every item again, while one more request costs at most the spec's
/// 250 ms. At 20 % loss each way twelve round trips in a row fail with 0.36¹² = 5·10⁻⁶.
const PASS_REQUESTS: u32 = 12;

/// ... and, on a vehicle that stops serving an item after a few sends of it
/// ([`Autopilot::download_sends`]), that many and this many more. MAVSDK is still serving
/// after n unanswered requests of one item only if it received at most four of them and every
/// answer was lost: at 20 % loss each way Σₖ≤₄ C(n,k) 0.8ᵏ 0.2ⁿ⁻ᵏ 0.2ᵏ an item, 1.9·10⁻⁵ for
/// n = 10 (a pass started for nothing in 0.4 % of 200-item read-backs), where it aborts one
/// 200-item read-back in four (0.2⁴ an item). Each request past ten waits the spec's 250 ms.
const PASS_REQUESTS_BUDGETED: u32 = 6;

/// ... and never sooner than this after the item was first asked for: a vehicle whose machine
/// is loaded answers in tens of milliseconds where the timeout learned one, and ten requests
/// went out before its first answer could (MAVSDK's vehicle side under load: read-backs that
/// started 100 passes in three seconds and failed). A second is four of the spec's item
/// timeouts, and MAVSDK's own (0.5 s) twice.
const PASS_WAIT: Duration = Duration::from_secs(1);

/// Passes the download may take per retry of the timing (100 with the spec's 5). PX4 aborts a
/// pass on any stale request: a link that duplicates a tenth of the datagrams and delays a
/// tenth of those past the next request aborts 1 % of requests, and a 199-item pass then
/// completes one time in seven (and a 233-item one in ten): twenty passes would leave one
/// read-back in eight unverified, a hundred one in 38 000 (0.9¹⁰⁰). A pass is only started again on an
/// explicit abort or a vehicle that is still heard, so the budget never spins on a dead link.
const PASSES_PER_RETRY: u32 = 20;

/// The spec's timeout for items while actively requesting them.
const ITEM_TIMEOUT: Duration = Duration::from_millis(250);

/// The share of request copies answered below which every request goes twice, back to back,
/// on a vehicle that answers every request of the item it last sent (PX4's "again", ArduPilot
/// any): a round trip then fails only when both copies or both answers are lost. 0.8 is 10 %
/// loss each way; lossless every request goes once. Measured over the copies since the first
/// item, from [`TWIN_AFTER`] on; the first pass only (see [`Download::twinned`]).
const TWIN_BELOW: f64 = 0.8;
const TWIN_AFTER: u32 = 16;

/// Items for which a vehicle that answered a resend as well as the request before it counts as
/// slow: long enough to cover a busy stretch of its machine, short enough that a moment of load
/// at the start of a read-back does not make every loss after it wait a doubled timeout.
const SLOW_ITEMS: u16 = 32;

pub struct Download {
    peer: Peer,
    autopilot: Autopilot,
    timing: Timing,
    rto: Rto,
    phase: Phase,
    items: Vec<Option<MISSION_ITEM_INT_DATA>>,
    /// The item asked for now, its requests, when the first and the latest went out.
    wanted: u16,
    requests: u32,
    first_sent_at: Duration,
    sent_at: Duration,
    /// The list request went unanswered and the download the vehicle may be serving for it was
    /// ended (see [`Autopilot::answers_list_while_serving`]): a count now answers nothing of ours.
    list_ended: bool,
    /// Passes started after the first.
    passes: u32,
    /// Refusals of the list request since the last answer.
    refusals: u32,
    last_refusal: Option<MavMissionResult>,
    last_progress: Duration,
    deadline: Duration,
    retries: u32,
    /// Request copies sent and items received while items are asked for: their ratio is how
    /// much of the link delivers both ways (the vehicle answers every copy it gets).
    copies: u32,
    answers: u32,
    /// The item up to which the vehicle counts as slow: a resend was answered as well as the
    /// request before it, [`SLOW_ITEMS`] items before (see [`Download::keeps_backoff`]).
    slow_until: Option<u16>,
    heard: Heard,
    result: Option<Result<Vec<MISSION_ITEM_INT_DATA>, LinkError>>,
}

impl Download {
    pub fn new(peer: Peer, autopilot: Autopilot, timing: Timing) -> Self {
        Download {
            peer,
            autopilot,
            timing,
            // A vehicle that serves an item only so many times gets no free resends: each
            // request is one of them, and doubling at once spreads its four sends over fifteen
            // timeouts instead of five (a vehicle answering late is not given up on).
            rto: if autopilot.download_sends().is_some() {
                Rto::doubling(timing)
            } else {
                Rto::new(timing)
            },
            phase: Phase::List,
            items: Vec::new(),
            wanted: 0,
            requests: 0,
            first_sent_at: Duration::ZERO,
            sent_at: Duration::ZERO,
            list_ended: false,
            passes: 0,
            refusals: 0,
            last_refusal: None,
            last_progress: Duration::ZERO,
            deadline: Duration::ZERO,
            retries: 0,
            copies: 0,
            answers: 0,
            slow_until: None,
            heard: Heard::default(),
            result: None,
        }
    }

    /// Passes the download needed beyond the first.
    pub fn passes(&self) -> u32 {
        self.passes
    }

    fn send_list(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.phase = Phase::List;
        self.list_ended = false;
        if self.requests > 0 {
            self.retries += 1;
        }
        self.requests += 1;
        self.sent_at = now;
        out.push(MavMessage::MISSION_REQUEST_LIST(
            MISSION_REQUEST_LIST_DATA {
                target_system: self.peer.system,
                target_component: self.peer.component,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            },
        ));
        self.deadline = now + self.rto.current().min(self.timing.timeout);
    }

    fn request(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        if seq != self.wanted || self.phase != Phase::Items {
            self.requests = 0;
            self.first_sent_at = now;
        }
        if self.requests > 0 {
            self.retries += 1;
        }
        self.phase = Phase::Items;
        self.wanted = seq;
        self.requests += 1;
        self.sent_at = now;
        let request = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        if self.twinned() {
            // The second copy is no resend for the round-trip timer: the two left together.
            self.retries += 1;
            self.copies += 1;
            out.push(request.clone());
        }
        self.copies += 1;
        out.push(request);
        self.deadline = now + self.rto.current().min(ITEM_TIMEOUT);
        tracing::trace!(
            t = now.as_secs_f64(),
            seq,
            requests = self.requests,
            timeout_ms = (self.deadline - now).as_secs_f64() * 1e3,
            "request"
        );
    }

    /// End what the vehicle may still hold open and start again from the list.
    fn new_pass(&mut self, now: Duration, why: &str, out: &mut Vec<MavMessage>) {
        if self.passes >= self.timing.retries * PASSES_PER_RETRY {
            let received = self.items.iter().flatten().count();
            let e = LinkError::Timeout {
                step: format!(
                    "the download was aborted {} times (last: {why}; {received} of {} items received)",
                    self.passes + 1,
                    self.items.len()
                ),
                retries: self.retries,
            };
            out.push(ack(
                self.peer,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ));
            return self.fail(e);
        }
        tracing::debug!(
            t = now.as_secs_f64(),
            wanted = self.wanted,
            "new download pass: {why}"
        );
        self.passes += 1;
        self.last_progress = now;
        self.rto.reset_backoff();
        out.push(ack(
            self.peer,
            MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
        ));
        // The list request follows on the timer, not with the ACK: sent together, a link that
        // reorders delivered the list first, and the ACK then ended the new pass (PX4 and MAVSDK
        // end a download on any GCS ACK).
        self.phase = Phase::List;
        self.requests = 0;
        self.deadline = now + self.rto.current();
    }

    fn finish(&mut self, out: &mut Vec<MavMessage>) {
        self.phase = Phase::Done;
        self.result = Some(Ok(download::finish(self.peer, &self.items, out)));
    }

    fn fail(&mut self, error: LinkError) {
        self.phase = Phase::Done;
        self.result = Some(Err(error));
    }

    fn on_count(&mut self, now: Duration, count: u16, out: &mut Vec<MavMessage>) {
        if self.requests == 1 {
            self.rto.sample(now - self.sent_at);
        }
        self.last_progress = now;
        self.refusals = 0;
        let n = usize::from(count);
        if self.items.len() != n {
            // A first pass, or the mission changed between passes: nothing kept applies.
            self.items = vec![None; n];
        }
        if n == 0 {
            return self.finish(out);
        }
        self.request(now, 0, out);
    }

    /// Whether requests go twice (see [`TWIN_BELOW`]): never to a vehicle that counts every
    /// request of an item against a budget of sends (MAVSDK), whose budget twins would halve.
    /// Nor after a pass ended early: a link that reorders delivers a twin after the next
    /// request, which PX4 answers by aborting ("Req. WP was unexpected"); through the lossy
    /// relay duplicating and reordering a tenth of the datagrams, 0 of 10 read-backs
    /// completed with twins for the whole download.
    fn twinned(&self) -> bool {
        self.passes == 0
            && self.autopilot.download_sends().is_none()
            && self.copies >= TWIN_AFTER
            && f64::from(self.answers) < TWIN_BELOW * f64::from(self.copies)
    }

    /// Whether an answer after resends keeps the doubled timeout for what is sent next
    /// (Karn's rule, [`Rto::answered_after_resends`]): only on a vehicle that counts every
    /// request of an item against a budget of sends (MAVSDK), and only once it showed itself
    /// slow by answering a resend as well as the request before it. A loaded machine that
    /// answers late then does not spend the sends of every item within milliseconds, while on
    /// a link that merely loses datagrams each item starts from the estimate again: kept
    /// always, 20 read-backs of 200 items from MAVSDK at 20 % loss took a median 2.4 s, 1.4 s
    /// without (`bench/vehicles_bench.py --kinds mavsdk`). Set only on such a vehicle.
    fn keeps_backoff(&self) -> bool {
        self.slow_until.is_some_and(|s| self.wanted <= s)
    }

    fn on_item(&mut self, now: Duration, it: &MISSION_ITEM_INT_DATA, out: &mut Vec<MavMessage>) {
        let seq = it.seq;
        self.answers += 1;
        tracing::trace!(t = now.as_secs_f64(), seq, wanted = self.wanted, "item");
        let i = usize::from(seq);
        if i >= self.items.len() {
            return;
        }
        if seq == self.wanted {
            if self.requests == 1 {
                self.rto.sample(now - self.sent_at);
            } else if !self.rto.answerable(now - self.sent_at) {
                // Sooner than any round trip after the latest request: the answer to one before,
                // and the timeout that resent it spurious. Every such request is one more for
                // the vehicle to serve: one of MAVSDK's four sends of the item, and on PX4 one
                // that, delayed past the next request, aborts the download.
                self.rto.spurious_timeout();
            }
            if self.requests > 1 && self.keeps_backoff() {
                self.rto.answered_after_resends();
            } else {
                // A doubled timeout kept through a run of losses costs 0.1 s and more.
                self.rto.reset_backoff();
            }
            self.last_progress = now;
            self.items[i] = Some(it.clone());
            if i + 1 == self.items.len() {
                if self.items.iter().all(Option::is_some) {
                    return self.finish(out);
                }
                // Cannot be: every item before was wanted and arrived in this pass or one before.
                return self.new_pass(now, "items missing at the end", out);
            }
            return self.request(now, seq + 1, out);
        }
        if seq < self.wanted && self.autopilot.goes_back_on_older_requests() {
            if self.items[i].is_none() {
                self.items[i] = Some(it.clone());
            }
            // An older item than the one before the wanted one: the vehicle went back (a
            // stale request of ours, overtaken on the link, reached it after a later one) and
            // now waits for the one after. The one just before, again, is the answer to a
            // resend the vehicle took before our request for the wanted item, which it has
            // therefore had: asking again would spend one of the wanted item's four sends,
            // whose second answer would ask again for the next, and so on for every item
            // after (one spurious timeout made a lossless 200-item read-back from MAVSDK send
            // two requests an item: 404 for 200 in the sim test).
            if seq + 1 < self.wanted {
                self.request(now, seq + 1, out);
            } else if self.autopilot.download_sends().is_some() {
                self.slow_until = Some(self.wanted.saturating_add(SLOW_ITEMS));
            }
        }
    }

    fn on_refusal(&mut self, now: Duration, result: MavMissionResult, out: &mut Vec<MavMessage>) {
        if self
            .autopilot
            .stale_download_error(result, self.phase == Phase::List)
        {
            return;
        }
        match self.phase {
            // Refused: ask again on the timer (the vehicle may be busy); refusals of every
            // request end the download.
            Phase::List => {
                self.refusals += 1;
                self.last_refusal = Some(result);
                if self.refusals > self.timing.retries {
                    let e = match result {
                        MavMissionResult::MAV_MISSION_DENIED => LinkError::Denied,
                        result => LinkError::Nack {
                            what: format!("the download, {} times", self.refusals),
                            result,
                        },
                    };
                    self.fail(e);
                }
            }
            // PX4 aborts a download so (and ignores every request after).
            Phase::Items => self.new_pass(now, &format!("{result:?} at item {}", self.wanted), out),
            Phase::Done => {}
        }
    }

    fn give_up(&mut self, out: &mut Vec<MavMessage>) {
        let step = match self.phase {
            Phase::List => match self.last_refusal {
                Some(r) => format!("MISSION_REQUEST_LIST was refused ({r:?})"),
                None => "MISSION_REQUEST_LIST was never answered".to_owned(),
            },
            _ => download::never_arrived(usize::from(self.wanted), &self.items),
        };
        out.push(ack(
            self.peer,
            MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
        ));
        self.fail(LinkError::Timeout {
            step,
            retries: self.retries,
        });
    }
}

impl Transfer for Download {
    type Output = Vec<MISSION_ITEM_INT_DATA>;

    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.last_progress = now;
        self.send_list(now, out);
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
        // A vehicle that rebooted mid-download answers nothing of this pass any more.
        if self.heard.note(now, header.sequence) && self.phase == Phase::Items {
            return self.new_pass(now, "the vehicle rebooted", out);
        }
        match download::answer(msg) {
            Some(Answer::Count(n)) if self.phase == Phase::List && !self.list_ended => {
                self.on_count(now, n, out)
            }
            Some(Answer::Item(it)) if self.phase == Phase::Items => self.on_item(now, it, out),
            Some(Answer::Refusal(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED))
                if self.phase == Phase::Items =>
            {
                self.fail(LinkError::Cancelled {
                    during: format!("the download (item {})", self.wanted),
                })
            }
            Some(Answer::Refusal(r)) => self.on_refusal(now, r, out),
            _ => {}
        }
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.phase == Phase::Done || now < self.deadline {
            return;
        }
        if now.saturating_sub(self.last_progress) >= self.timing.give_up_after() {
            return self.give_up(out);
        }
        if self.phase == Phase::List
            && self.requests > 0
            && !self.list_ended
            && !self.autopilot.answers_list_while_serving()
        {
            // The count or our request was lost: end what the vehicle may serve, and ask again
            // once the ACK is surely there (sent together, a link that reorders delivers the
            // list request first and the ACK ends the download it started). Half a timeout
            // is time enough for that and no back-off: the list request is what goes again.
            self.list_ended = true;
            out.push(ack(
                self.peer,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ));
            self.deadline = now + (self.rto.current() / 2).min(self.timing.timeout);
            return;
        }
        self.rto.back_off();
        match self.phase {
            Phase::List => self.send_list(now, out),
            Phase::Items => {
                // Heard since the item was first asked for: a vehicle that went quiet for good
                // is not sent a new pass, and one that sends a heartbeat a second is not waited
                // on for the next one.
                let heard = self.heard.at().is_some_and(|h| h > self.first_sent_at);
                let most = match self.autopilot.download_sends() {
                    Some(sends) => sends + PASS_REQUESTS_BUDGETED,
                    None => PASS_REQUESTS,
                };
                let waited = now - self.first_sent_at >= PASS_WAIT;
                if self.requests >= most && heard && waited {
                    return self.new_pass(
                        now,
                        &format!("item {} asked for {} times", self.wanted, self.requests),
                        out,
                    );
                }
                self.request(now, self.wanted, out)
            }
            Phase::Done => {}
        }
    }

    fn deadline(&self) -> Duration {
        self.deadline
    }

    fn poll(&mut self) -> Status<Self::Output> {
        Status::take(&mut self.result)
    }

    fn progress(&self) -> Progress {
        Progress {
            done: self.items.iter().flatten().count(),
            total: self.items.len(),
        }
    }

    fn retries(&self) -> u32 {
        self.retries
    }
}
