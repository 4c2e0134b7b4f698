//! Download: MISSION_REQUEST_LIST, MISSION_COUNT back, then MISSION_REQUEST_INT for every item
//! (a window of them outstanding at once, as MAVProxy does, so a download is not one round trip
//! per item), and MISSION_ACK ACCEPTED once all are in. Items may arrive in any order and more
//! than once.
//!
//! **Losses.** A vehicle answers requests one by one in the order they reach it, so every
//! request is numbered, and an item that arrives is the answer to a request later than the one
//! the previous arrival answered: the first request for that item after it (the *pin*). A
//! missing item whose latest request is before the pin was lost, on the way there or back, and
//! is asked for again at once, instead of waiting for a timer of at least a millisecond (an
//! item takes about ten microseconds on loopback). On a link seen to reorder (an item arrives
//! with no request for it after the pin) one answer more is asked for. The retransmit timer
//! asks again for the missing item asked for longest ago, and only that one: its answer moves
//! the pin past the others, and a vehicle that only paused is not sent a request for each
//! of them every round (the simulated mock-like vehicle was sent 7.7 requests per item at 20 %
//! loss, and took 0.64 s for 1 000 items against 0.15 s lossless).

use crate::link::LinkError;
use crate::link::autopilot::Autopilot;
use crate::link::download::{self, Answer, Phase};
use crate::link::transfer::{
    FIRST_COPIES, Peer, Progress, Rto, Status, Timing, Transfer, ack, from_peer,
};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA, MavMessage,
    MavMissionResult, MavMissionType,
};
use std::collections::BTreeSet;
use std::time::Duration;

/// Answers more, beyond the pin, asked for before a request counts as lost once the link has
/// been seen to reorder.
const REORDER_MARGIN: u64 = 1;

/// Timer rounds without an item, the vehicle heard meanwhile, that show a vehicle ignoring
/// requests it does not expect (MAVSDK ignores a request for a later item than its next). At
/// 20 % loss each way five rounds in a row fail with 0.36⁵ = 0.6 %, and then the download only
/// goes on as the spec has it.
const SILENT_ROUNDS: u32 = 5;

pub struct Download {
    peer: Peer,
    autopilot: Autopilot,
    timing: Timing,
    rto: Rto,
    phase: Phase,
    items: Vec<Option<MISSION_ITEM_INT_DATA>>,
    requests: Vec<u32>,
    /// The seq and sending time of every request sent, in order: request number k (from 1) is
    /// `request_log[k - 1]`.
    request_log: Vec<(u16, Duration)>,
    /// Each seq's latest request number (0: never requested).
    latest: Vec<u64>,
    /// A lower bound on the number of the request the vehicle answered last.
    pin: u64,
    reorders: bool,
    /// Requested and not yet received.
    missing: BTreeSet<u16>,
    /// Every seq below this has been requested at least once.
    next: u16,
    received: usize,
    list_sent_at: Duration,
    list_sends: u32,
    /// Refusals of the list request since it was last answered (see `on_refusal`).
    refusals: u32,
    /// Timer rounds since an item last arrived, and whether the vehicle was heard since.
    silent_rounds: u32,
    heard_since_item: bool,
    last_progress: Duration,
    deadline: Duration,
    retries: u32,
    result: Option<Result<Vec<MISSION_ITEM_INT_DATA>, LinkError>>,
}

impl Download {
    pub fn new(peer: Peer, autopilot: Autopilot, timing: Timing) -> Self {
        Download {
            peer,
            autopilot,
            timing,
            rto: Rto::new(timing),
            phase: Phase::List,
            items: Vec::new(),
            requests: Vec::new(),
            request_log: Vec::new(),
            latest: Vec::new(),
            pin: 0,
            reorders: false,
            missing: BTreeSet::new(),
            next: 0,
            received: 0,
            list_sent_at: Duration::ZERO,
            list_sends: 0,
            refusals: 0,
            silent_rounds: 0,
            heard_since_item: false,
            last_progress: Duration::ZERO,
            deadline: Duration::ZERO,
            retries: 0,
            result: None,
        }
    }

    fn send_list(&mut self, now: Duration, copies: usize, out: &mut Vec<MavMessage>) {
        self.list_sent_at = now;
        self.list_sends += 1;
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        out.extend(std::iter::repeat_n(list, copies));
        self.deadline = now + self.rto.current();
    }

    fn request(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        out.push(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        self.requests[usize::from(seq)] += 1;
        self.request_log.push((seq, now));
        self.latest[usize::from(seq)] = self.request_log.len() as u64;
        self.missing.insert(seq);
    }

    fn latest_request_at(&self, seq: u16) -> Option<Duration> {
        let k = usize::try_from(self.latest[usize::from(seq)]).ok()?;
        self.request_log.get(k.checked_sub(1)?).map(|&(_, t)| t)
    }

    /// Item `seq` arrived (for the first time): move the pin to the first request for it after
    /// the pin, and ask again for every missing item whose latest request is before it.
    fn on_arrival(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        let from = usize::try_from(self.pin).unwrap_or(usize::MAX);
        // A request sent since the answer could have left the vehicle is not the one answered
        // (on a reordering link, a re-request just made for this item would otherwise move the
        // pin past requests whose answers are still on their way: 3 requests per item with
        // 0.2 ms of jitter on a 0.3 ms link, no loss).
        let answerable = now.saturating_sub(self.rto.shortest() / 2);
        match self
            .request_log
            .get(from..)
            .and_then(|rest| rest.iter().position(|&(s, t)| s == seq && t <= answerable))
        {
            Some(i) => self.pin += i as u64 + 1,
            // Answered before the request the pin stands on: the link reorders.
            None => self.reorders = true,
        }
        let margin = if self.reorders { REORDER_MARGIN } else { 0 };
        let lost: Vec<u16> = self
            .missing
            .iter()
            .copied()
            .filter(|&s| self.latest[usize::from(s)] + margin < self.pin)
            .collect();
        for s in lost {
            self.retries += 1;
            self.request(now, s, out);
        }
    }

    fn fill_window(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        while self.missing.len() < usize::from(self.timing.download_window.max(1))
            && usize::from(self.next) < self.items.len()
        {
            if self.items[usize::from(self.next)].is_none() {
                self.request(now, self.next, out);
            }
            self.next += 1;
        }
        self.deadline = now + self.rto.current();
    }

    /// A MISSION_ACK error. An ERROR before the count, or from ArduPilot, is stale and
    /// ignored; other refusals of the list request are asked again on the timer, and only
    /// refusals of every request end the download. During the items, an error from another
    /// autopilot is a vehicle that does not take requests out of order (PX4 aborts so): the
    /// download goes again as the spec has it.
    fn on_refusal(&mut self, result: MavMissionResult, out: &mut Vec<MavMessage>) {
        if self
            .autopilot
            .stale_download_error(result, self.phase == Phase::List)
        {
            return;
        }
        match (self.phase, result) {
            (Phase::Items, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED) => {
                self.fail(LinkError::Cancelled {
                    during: "the download".into(),
                })
            }
            (Phase::Items, result) => {
                out.push(ack(
                    self.peer,
                    MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                ));
                self.fail(LinkError::NotPipelined(format!(
                    "it answered a download request with {result:?}"
                )))
            }
            (Phase::List, result) => {
                self.refusals += 1;
                if self.refusals > self.timing.retries {
                    self.fail(match result {
                        MavMissionResult::MAV_MISSION_DENIED => LinkError::Denied,
                        result => LinkError::Nack {
                            what: format!("the download, {} times", self.refusals),
                            result,
                        },
                    })
                }
            }
            (Phase::Done, _) => {}
        }
    }

    fn finish(&mut self, out: &mut Vec<MavMessage>) {
        self.phase = Phase::Done;
        self.result = Some(Ok(download::finish(self.peer, &self.items, out)));
    }

    fn fail(&mut self, error: LinkError) {
        self.phase = Phase::Done;
        self.result = Some(Err(error));
    }
}

impl Transfer for Download {
    type Output = Vec<MISSION_ITEM_INT_DATA>;

    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.last_progress = now;
        // The vehicle answers each copy with MISSION_COUNT; those after the first are ignored.
        // With a round trip measured (the vehicle probe's), a lost list costs a timeout of
        // that size, and one copy goes, as the spec has it.
        let copies = if self.timing.measured_rtt.is_some() {
            1
        } else {
            FIRST_COPIES
        };
        self.send_list(now, copies, out);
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
        self.heard_since_item = true;
        match download::answer(msg) {
            Some(Answer::Count(count)) if self.phase == Phase::List => {
                if self.list_sends == 1 {
                    self.rto.sample(now - self.list_sent_at);
                }
                self.last_progress = now;
                let n = usize::from(count);
                if n == 0 {
                    return self.finish(out);
                }
                self.items = vec![None; n];
                self.requests = vec![0; n];
                self.latest = vec![0; n];
                self.phase = Phase::Items;
                self.fill_window(now, out);
            }
            Some(Answer::Item(it)) if self.phase == Phase::Items => {
                let i = usize::from(it.seq);
                if i >= self.items.len() || self.items[i].is_some() {
                    return;
                }
                if self.requests[i] == 1
                    && let Some(t) = self.latest_request_at(it.seq)
                {
                    self.rto.sample(now - t);
                }
                self.rto.reset_backoff();
                self.silent_rounds = 0;
                self.heard_since_item = false;
                self.items[i] = Some(it.clone());
                self.missing.remove(&it.seq);
                self.received += 1;
                self.last_progress = now;
                if self.received == self.items.len() {
                    return self.finish(out);
                }
                self.on_arrival(now, it.seq, out);
                self.fill_window(now, out);
            }
            Some(Answer::Refusal(r)) => self.on_refusal(r, out),
            _ => {}
        }
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.phase == Phase::Done || now < self.deadline {
            return;
        }
        if now.saturating_sub(self.last_progress) >= self.timing.give_up_after() {
            let step = match self.phase {
                Phase::List => "MISSION_REQUEST_LIST was never answered".to_owned(),
                _ => {
                    let missing = self.items.iter().position(|i| i.is_none()).unwrap_or(0);
                    download::never_arrived(missing, &self.items)
                }
            };
            out.push(ack(
                self.peer,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ));
            return self.fail(LinkError::Timeout {
                step,
                retries: self.retries,
            });
        }
        self.retries += 1;
        self.rto.back_off();
        match self.phase {
            Phase::List => self.send_list(now, 1, out),
            _ => {
                self.silent_rounds += 1;
                if self.silent_rounds > SILENT_ROUNDS && self.heard_since_item {
                    out.push(ack(
                        self.peer,
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                    ));
                    return self.fail(LinkError::NotPipelined(format!(
                        "{} requests in a row unanswered while the vehicle is heard",
                        self.silent_rounds
                    )));
                }
                let oldest = self
                    .missing
                    .iter()
                    .copied()
                    .min_by_key(|&s| self.latest[usize::from(s)]);
                if let Some(s) = oldest {
                    self.request(now, s, out);
                }
                self.deadline = now + self.rto.current();
            }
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
            done: self.received,
            total: self.items.len(),
        }
    }

    fn retries(&self) -> u32 {
        self.retries
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::link::sim::{self, LinkModel, VEHICLE, Vehicle, VehicleOptions};

    #[test]
    fn lossy_download_returns_every_item_in_order() {
        let link = LinkModel {
            loss: 0.2,
            duplicate: 0.1,
            jitter: Duration::from_millis(2),
            ..Default::default()
        };
        for seed in 0..20 {
            let run = sim::download_mission(90, link, seed, Duration::from_secs(60));
            let got = run.result.unwrap();
            crate::link::verify::compare(&sim::mission(90), &got, sim::EXACT).unwrap();
        }
    }

    #[test]
    fn lossless_with_a_measured_round_trip_every_message_goes_once() {
        // `sortie upload` and `download` start transfers from the vehicle probe's round trip;
        // then a lost list costs a short timeout, and the vehicle sees one request for the
        // list, one for each item (the final ACK goes FINAL_ACKS times, for PX4's sake).
        let link = LinkModel::mock_like(0.0);
        for (measured, lists) in [(None, FIRST_COPIES), (Some(link.idle_round_trip()), 1)] {
            let mut v = [Vehicle::new(VEHICLE, VehicleOptions::default())];
            v[0].mission = sim::mission(100);
            let timing = Timing {
                measured_rtt: measured,
                ..Timing::default()
            };
            let d = Download::new(VEHICLE, crate::link::Autopilot::ArduPilot, timing);
            let run = sim::run(d, &mut v, link, 1, Duration::from_secs(60));
            run.result.as_ref().unwrap();
            let sent = run
                .sent_by_gcs
                .iter()
                .filter(|m| matches!(m, MavMessage::MISSION_REQUEST_LIST(_)))
                .count();
            assert_eq!(sent, lists, "{measured:?}");
            if measured.is_some() {
                assert_eq!(run.requests_sent(), 100);
            }
        }
    }

    /// Download `n` items over `link`: the run and the requests sent per item.
    fn download(
        n: usize,
        link: LinkModel,
        seed: u64,
    ) -> (sim::Run<Vec<MISSION_ITEM_INT_DATA>>, f64) {
        let run = sim::download_mission(n, link, seed, Duration::from_secs(600));
        let got = run
            .result
            .as_ref()
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        crate::link::verify::compare(&sim::mission(n), got, sim::EXACT).unwrap();
        let per_item = run.requests_sent() as f64 / n as f64;
        (run, per_item)
    }

    #[test]
    fn a_lost_item_is_asked_for_again_at_once_not_on_the_timer() {
        // Lossless, 1 000 items take 0.076 s (a window of 8 on a 0.6 ms round trip). At 20 %
        // loss each way a third of the requests get no answer; asked again only on the timer
        // (with every other missing item), the download took 0.34 s, and 0.9 s when the first
        // list request's round was lost.
        let (lossless, _) = download(1000, LinkModel::default(), 1);
        let link = LinkModel {
            loss: 0.2,
            ..Default::default()
        };
        for seed in 0..10 {
            let (run, per_item) = download(1000, link, seed);
            assert!(
                run.elapsed < lossless.elapsed * 5 / 2,
                "seed {seed}: {:?} against {:?} lossless",
                run.elapsed,
                lossless.elapsed
            );
            // Each request is answered with probability 0.64: 1.56 per item at best.
            assert!(
                per_item < 1.8,
                "seed {seed}: {per_item:.2} requests per item"
            );
        }
    }

    #[test]
    fn a_vehicle_that_pauses_or_reorders_is_not_flooded_with_requests() {
        // The timer used to ask again for every missing item, each round, while the vehicle
        // (like the Python mock) sat in a pause: 1.26 requests per item lossless, 7.7 at 20 %.
        let (_, per_item) = download(1000, LinkModel::mock_like(0.0), 1);
        assert!(per_item < 1.1, "{per_item:.2} requests per item");
        for seed in 0..5 {
            let (_, per_item) = download(1000, LinkModel::mock_like(0.2), seed);
            assert!(
                per_item < 2.0,
                "seed {seed}: {per_item:.2} requests per item"
            );
        }
        // Answers overtaking one another are not losses: 3.1 requests per item when a request
        // just made again was taken for the one answered.
        let jitter = LinkModel {
            jitter: Duration::from_micros(200),
            ..Default::default()
        };
        for seed in 0..5 {
            let (_, per_item) = download(1000, jitter, seed);
            assert!(
                per_item < 1.5,
                "seed {seed}: {per_item:.2} requests per item"
            );
        }
    }

    #[test]
    fn empty_mission_and_silent_vehicle() {
        let mut v = [Vehicle::new(VEHICLE, VehicleOptions::default())];
        let run = sim::run(
            Download::new(VEHICLE, Autopilot::ArduPilot, Timing::default()),
            &mut v,
            LinkModel::default(),
            1,
            Duration::from_secs(60),
        );
        assert!(run.result.unwrap().is_empty());
        let run = sim::run(
            Download::new(VEHICLE, Autopilot::ArduPilot, Timing::default()),
            &mut [],
            LinkModel::default(),
            1,
            Duration::from_secs(60),
        );
        assert!(
            matches!(run.result, Err(LinkError::Timeout { step, .. }) if step.contains("REQUEST_LIST"))
        );
    }
}
