//! Upload: MISSION_COUNT, then one MISSION_ITEM_INT per request, until MISSION_ACK ACCEPTED.
//!
//! The vehicle drives the transfer; we answer MISSION_REQUEST and MISSION_REQUEST_INT alike
//! (ArduPilot still asks with the deprecated one) with MISSION_ITEM_INT. What this machine adds
//! to the spec, and why:
//! - A lost item or request would otherwise cost the vehicle's own re-request timer (1 s on
//!   ArduPilot). We resend the item the vehicle last asked for after an estimated retransmit
//!   timeout; if the vehicle already had it, it answers INVALID_SEQUENCE and asks again, which is
//!   harmless (and INVALID_SEQUENCE is never fatal here).
//! - A request for an item we sent less than one retransmit timeout ago is a duplicate of one
//!   already answered (a duplicated datagram, or the vehicle's re-request after one of our
//!   resends): answering it would double every later item, so it is skipped; if our answer was
//!   in fact lost, the timer resends it. Any later duplicate is answered again.
//! - NO_SPACE or ERROR in answer to MISSION_COUNT is retried once after `timeout`: ArduPilot
//!   answers so for about a second after boot. A second refusal is final.
//! - If the final MISSION_ACK is lost the vehicle is idle and may ignore (or NACK) our resend of
//!   the last item; after a few resends the whole upload is restarted from MISSION_COUNT rather
//!   than assuming success: success is reported only on MISSION_ACK ACCEPTED after every item
//!   was requested.
//! - The first MISSION_COUNT is sent twice (see `start`).
//! - An INVALID_SEQUENCE after a resend means the vehicle had the item and its request for
//!   the next was lost; ArduPilot would wait a second to ask again, so we send the next item
//!   at once (see `on_invalid_sequence`).
//! - On a link that loses much (more than one item in about seven needing a resend, estimated
//!   as the upload goes), every item is sent twice. Each recovery otherwise costs a
//!   retransmit timeout, at least a millisecond, while a lossless item takes well under one
//!   on loopback. The second copy reaches a vehicle that already has the first as a wrong seq:
//!   it answers INVALID_SEQUENCE (ignored here) and, like our mock, may ask again for the next
//!   item, which doubles the requests too; those repeats fall in the duplicate window.
//! - On a real error (a NACK, a request beyond the mission, giving up) we send
//!   MISSION_ACK OPERATION_CANCELLED so the vehicle returns to idle.

use super::LinkError;
use super::transfer::{
    Peer, Progress, Rto, Status, Timing, Transfer, ack, for_us, from_peer, is_mission,
};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MavMessage, MavMissionResult,
    MavMissionType,
};
use std::time::Duration;

/// Share of items needing a resend above which every item is sent twice, and below which
/// it is sent once again.
const LOSSY_ON: f64 = 0.15;
const LOSSY_OFF: f64 = 0.03;

/// Resends of the last item, while waiting for the final ACK, before restarting the upload.
const ACK_RESENDS: u32 = 2;

/// What a successful upload reports.
#[derive(Debug, Clone, PartialEq)]
pub struct UploadReport {
    pub items: usize,
    pub retries: u32,
    /// Whole uploads started again because the final MISSION_ACK went missing.
    pub restarts: u32,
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
    highest: Option<u16>,
    /// The item we believe the vehicle waits for: the last one it asked for, or one beyond
    /// when an INVALID_SEQUENCE showed it already has that (see `on_invalid_sequence`).
    target: Option<u16>,
    /// Whether the timer has resent `target` since it last changed.
    target_resent: bool,
    count_sent_at: Duration,
    count_sends: u32,
    last_progress: Duration,
    deadline: Duration,
    retries: u32,
    restarts: u32,
    busy_retries_left: u32,
    ack_resends: u32,
    /// When the vehicle was last heard (any message).
    last_heard: Option<Duration>,
    /// Resends since the vehicle last asked for a new item.
    stalled: u32,
    /// Share of recent items that needed a resend (exponentially weighted).
    loss: f64,
    /// Send every item twice (see the module docs).
    lossy: bool,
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
        if items.len() > usize::from(u16::MAX) {
            return Err(LinkError::InvalidMission(format!(
                "{} items do not fit a 16-bit sequence number",
                items.len()
            )));
        }
        let mut addressed = Vec::with_capacity(items.len());
        for (i, it) in items.iter().enumerate() {
            if usize::from(it.seq) != i {
                return Err(LinkError::InvalidMission(format!(
                    "item {i} carries sequence number {}",
                    it.seq
                )));
            }
            addressed.push(MISSION_ITEM_INT_DATA {
                target_system: peer.system,
                target_component: peer.component,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                ..*it
            });
        }
        let n = addressed.len();
        Ok(Upload {
            peer,
            items: addressed,
            timing,
            rto: Rto::new(timing),
            phase: Phase::Count,
            sent_at: vec![None; n],
            sends: vec![0; n],
            highest: None,
            target: None,
            target_resent: false,
            count_sent_at: Duration::ZERO,
            count_sends: 0,
            last_progress: Duration::ZERO,
            deadline: Duration::ZERO,
            retries: 0,
            restarts: 0,
            busy_retries_left: 1,
            ack_resends: 0,
            last_heard: None,
            stalled: 0,
            loss: 0.0,
            lossy: false,
            result: None,
        })
    }

    fn count(&self) -> u16 {
        // Checked in `new`.
        self.items.len() as u16
    }

    fn send_count(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.phase = Phase::Count;
        self.sent_at.iter_mut().for_each(|t| *t = None);
        self.sends.iter_mut().for_each(|s| *s = 0);
        self.highest = None;
        self.target = None;
        self.target_resent = false;
        self.ack_resends = 0;
        self.count_sent_at = now;
        self.count_sends += 1;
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
        let copies = if self.lossy { 2 } else { 1 };
        for _ in 0..copies {
            out.push(MavMessage::MISSION_ITEM_INT(self.items[i].clone()));
        }
        self.sent_at[i] = Some(now);
        self.sends[i] += 1;
        self.deadline = now + self.rto.current();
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
            // Timed from the latest MISSION_COUNT even when it was resent: if the answer was
            // to an earlier one the sample is too short, which only makes the next resend
            // early, and later items give clean samples. Without it item 0 would wait on the
            // initial 250 ms whenever the count had to be resent.
            if self.highest.is_none() {
                self.rto.sample(now - self.count_sent_at);
            }
            self.phase = Phase::Items;
        }
        if self.highest.is_none_or(|h| seq > h) {
            if let Some(h) = self.highest
                && seq == h + 1
                && self.sends[usize::from(h)] == 1
                && let Some(t) = self.sent_at[usize::from(h)]
            {
                self.rto.sample(now - t);
            }
            self.highest = Some(seq);
            self.target = Some(seq);
            self.target_resent = false;
            self.last_progress = now;
            self.note_loss();
            self.rto.reset_backoff();
            self.ack_resends = 0;
        }
        if self.highest == Some(seq) && self.target > self.highest {
            // The vehicle asks again for what it last asked: the guess was wrong.
            self.target = Some(seq);
            self.target_resent = false;
        }
        if let Some(t) = self.sent_at[usize::from(seq)]
            && now.saturating_sub(t) < self.rto.current()
        {
            return;
        }
        self.send_item(now, seq, out);
    }

    fn on_ack(&mut self, now: Duration, a: &MISSION_ACK_DATA, out: &mut Vec<MavMessage>) {
        use MavMissionResult::*;
        let count = self.count();
        // The last item sent in this attempt: ACCEPTED can only be ours from here on (the
        // request for the last item may itself have been lost, see `on_invalid_sequence`).
        let all_requested = count == 0 || self.sent_at[usize::from(count - 1)].is_some();
        match a.mavtype {
            MAV_MISSION_ACCEPTED => {
                let finished = match self.phase {
                    Phase::Items => all_requested,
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
                        opaque_id: a.opaque_id,
                    }));
                }
            }
            MAV_MISSION_INVALID_SEQUENCE => self.on_invalid_sequence(now, out),
            // Answers to the counts sent before the pause (the first goes out twice).
            MAV_MISSION_NO_SPACE | MAV_MISSION_ERROR if self.phase == Phase::Busy => {}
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
                let during = match self.highest {
                    None => "the mission count".to_owned(),
                    Some(h) => format!("item {h} of {count}"),
                };
                self.fail(LinkError::Cancelled { during }, false, out)
            }
            _ if self.phase == Phase::Items && all_requested && self.ack_resends > 0 => {
                // The vehicle may have finished (its ACCEPTED lost) and now refuses our resend
                // of the last item: start again rather than guess.
                self.restart(now, out);
            }
            result => {
                let what = match (self.phase, self.highest) {
                    (Phase::Items, Some(h)) => format!("item {h} of {count}"),
                    _ => format!("the mission count ({count} items)"),
                };
                self.fail(LinkError::Nack { what, result }, true, out)
            }
        }
    }

    /// ArduPilot answers an item it already has with INVALID_SEQUENCE and nothing else, then
    /// waits a second before asking again. If that came after the timer resent the item we
    /// believed the vehicle waits for, the vehicle had it and its request for the next one was
    /// lost: move the target one on and send that item now. One step per timer resend, so a
    /// wrong guess (a stale INVALID_SEQUENCE) cannot run ahead; any request from the vehicle
    /// sets the target back to what it really wants.
    fn on_invalid_sequence(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let Some(t) = self.target else { return };
        if self.phase != Phase::Items || !self.target_resent || t + 1 >= self.count() {
            return;
        }
        self.target = Some(t + 1);
        self.target_resent = false;
        self.send_item(now, t + 1, out);
    }

    /// Update the loss estimate as an item completes; switch redundancy on above
    /// [`LOSSY_ON`] and off below [`LOSSY_OFF`] (apart, so the lower loss that redundancy
    /// itself brings does not switch it straight off again).
    fn note_loss(&mut self) {
        let x = if self.stalled > 0 { 1.0 } else { 0.0 };
        self.loss = 0.9 * self.loss + 0.1 * x;
        self.stalled = 0;
        if self.loss > LOSSY_ON {
            self.lossy = true;
        } else if self.loss < LOSSY_OFF {
            self.lossy = false;
        }
    }

    fn restart(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.restarts >= self.timing.retries {
            let e = LinkError::Timeout {
                step: format!(
                    "no MISSION_ACK after the last of {} items, {} uploads in a row",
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
        self.last_progress = now;
        self.send_count(now, out);
        // The first count goes out twice: with no round trip measured yet, a lost one would
        // cost the whole initial timeout. A repeated count before any item restarts nothing
        // (vehicles re-request item 0), and the second request for item 0 is a duplicate.
        if let Some(count) = out.last().cloned() {
            out.push(count);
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
        self.last_heard = Some(now);
        #[allow(deprecated)] // MISSION_REQUEST is what ArduPilot sends
        match msg {
            MavMessage::MISSION_REQUEST_INT(r)
                if for_us(r.target_system, r.target_component) && is_mission(r.mission_type) =>
            {
                self.on_request(now, r.seq, out)
            }
            MavMessage::MISSION_REQUEST(r)
                if for_us(r.target_system, r.target_component) && is_mission(r.mission_type) =>
            {
                self.on_request(now, r.seq, out)
            }
            MavMessage::MISSION_ACK(a)
                if for_us(a.target_system, a.target_component) && is_mission(a.mission_type) =>
            {
                self.on_ack(now, a, out)
            }
            _ => {}
        }
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.phase == Phase::Done || now < self.deadline {
            return;
        }
        let count = self.count();
        if now.saturating_sub(self.last_progress) >= self.timing.give_up_after() {
            let step = match (self.phase, self.highest) {
                (Phase::Items, Some(h)) if h + 1 == count => {
                    format!("no MISSION_ACK after the last of {count} items")
                }
                (Phase::Items, Some(h)) => {
                    format!("item {} of {count} was never requested", h + 1)
                }
                _ => format!("MISSION_COUNT ({count} items) was never answered"),
            };
            // Whether the vehicle went quiet altogether or was heard after it stopped asking
            // (a heartbeat, an answer to a resend) tells an operator where to look.
            let step = match self.last_heard {
                Some(t) if t > self.last_progress => format!(
                    "{step}; the vehicle is still heard, so it dropped the upload (after a reboot?)"
                ),
                Some(t) => format!(
                    "{step}; nothing heard from the vehicle for {:.1} s",
                    (now - t).as_secs_f64()
                ),
                None => format!("{step}; nothing heard from the vehicle since the start"),
            };
            let e = LinkError::Timeout {
                step,
                retries: self.retries,
            };
            return self.fail(e, true, out);
        }
        match (self.phase, self.target) {
            (Phase::Busy, _) => self.send_count(now, out),
            (Phase::Items, Some(h)) => {
                if h + 1 == count {
                    self.ack_resends += 1;
                    if self.ack_resends > ACK_RESENDS {
                        return self.restart(now, out);
                    }
                }
                self.retries += 1;
                self.stalled += 1;
                self.rto.back_off();
                self.target_resent = true;
                self.send_item(now, h, out);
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
            _ => self.highest.map_or(0, |h| usize::from(h) + 1),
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
        let items = sim::mission(n);
        let mut v = [Vehicle::new(VEHICLE, vopts)];
        let up = Upload::new(VEHICLE, &items, Timing::default()).unwrap();
        let run = sim::run(up, &mut v, link, seed, LIMIT);
        let [v] = v;
        (run, v)
    }

    fn same_mission(a: &[MISSION_ITEM_INT_DATA], b: &[MISSION_ITEM_INT_DATA]) {
        assert_eq!(a.len(), b.len());
        crate::link::verify::compare(a, b).unwrap();
    }

    #[test]
    fn lossless_upload_sends_each_item_once() {
        let (run, v) = upload(60, VehicleOptions::default(), LinkModel::default(), 1);
        let report = run.result.unwrap();
        assert_eq!((report.items, report.retries, report.restarts), (60, 0, 0));
        same_mission(&v.mission, &sim::mission(60));
        let items_sent = run
            .sent_by_gcs
            .iter()
            .filter(|m| matches!(m, MavMessage::MISSION_ITEM_INT(_)))
            .count();
        assert_eq!(items_sent, 60);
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
            let items_sent = run
                .sent_by_gcs
                .iter()
                .filter(|m| matches!(m, MavMessage::MISSION_ITEM_INT(_)))
                .count();
            // Each item goes out twice once the link is seen to be lossy, plus recovery; a
            // lost final ACK costs a whole second upload. Without the duplicate window this
            // would grow with every duplicate on the link.
            let attempts = report.restarts as usize + 1;
            assert!(
                items_sent <= 120 * 3 * attempts,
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
        let items_sent = run
            .sent_by_gcs
            .iter()
            .filter(|m| matches!(m, MavMessage::MISSION_ITEM_INT(_)))
            .count();
        assert_eq!(items_sent, 15);
    }

    #[test]
    fn an_early_accepted_is_not_success() {
        let items = sim::mission(3);
        let mut up = Upload::new(VEHICLE, &items, Timing::default()).unwrap();
        let mut out = Vec::new();
        up.start(Duration::ZERO, &mut out);
        let h = MavHeader {
            system_id: 7,
            component_id: 1,
            sequence: 0,
        };
        let accepted = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
            ..Default::default()
        });
        up.on_message(Duration::from_millis(1), &h, &accepted, &mut out);
        assert!(matches!(up.poll(), Status::Busy));
        let bad_seq = Upload::new(VEHICLE, &items[1..], Timing::default());
        assert!(matches!(bad_seq, Err(LinkError::InvalidMission(_))));
    }
}
