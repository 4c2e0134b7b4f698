//! Download: MISSION_REQUEST_LIST, MISSION_COUNT back, then MISSION_REQUEST_INT for every item
//! (a window of them outstanding at once, as MAVProxy does, so a download is not one round trip
//! per item), and MISSION_ACK ACCEPTED once all are in. Items may arrive in any order and more
//! than once; missing ones are asked for again after the retransmit timeout.

use super::LinkError;
use super::transfer::{
    Peer, Progress, Rto, Status, Timing, Transfer, ack, for_us, from_peer, is_mission,
};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA, MavMessage,
    MavMissionResult, MavMissionType,
};
use std::time::Duration;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    List,
    Items,
    Done,
}

pub struct Download {
    peer: Peer,
    timing: Timing,
    rto: Rto,
    phase: Phase,
    items: Vec<Option<MISSION_ITEM_INT_DATA>>,
    requested_at: Vec<Option<Duration>>,
    requests: Vec<u32>,
    /// Every seq below this has been requested at least once.
    next: u16,
    received: usize,
    list_sent_at: Duration,
    list_sends: u32,
    last_progress: Duration,
    deadline: Duration,
    retries: u32,
    result: Option<Result<Vec<MISSION_ITEM_INT_DATA>, LinkError>>,
}

impl Download {
    pub fn new(peer: Peer, timing: Timing) -> Self {
        Download {
            peer,
            timing,
            rto: Rto::new(timing),
            phase: Phase::List,
            items: Vec::new(),
            requested_at: Vec::new(),
            requests: Vec::new(),
            next: 0,
            received: 0,
            list_sent_at: Duration::ZERO,
            list_sends: 0,
            last_progress: Duration::ZERO,
            deadline: Duration::ZERO,
            retries: 0,
            result: None,
        }
    }

    fn send_list(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.list_sent_at = now;
        self.list_sends += 1;
        out.push(MavMessage::MISSION_REQUEST_LIST(
            MISSION_REQUEST_LIST_DATA {
                target_system: self.peer.system,
                target_component: self.peer.component,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            },
        ));
        self.deadline = now + self.rto.current();
    }

    fn request(&mut self, now: Duration, seq: u16, out: &mut Vec<MavMessage>) {
        out.push(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        self.requested_at[usize::from(seq)] = Some(now);
        self.requests[usize::from(seq)] += 1;
    }

    fn outstanding(&self) -> usize {
        usize::from(self.next)
            - self.items[..usize::from(self.next)]
                .iter()
                .filter(|i| i.is_some())
                .count()
    }

    fn fill_window(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let mut outstanding = self.outstanding();
        while outstanding < usize::from(self.timing.download_window.max(1))
            && usize::from(self.next) < self.items.len()
        {
            if self.items[usize::from(self.next)].is_none() {
                self.request(now, self.next, out);
                outstanding += 1;
            }
            self.next += 1;
        }
        self.deadline = now + self.rto.current();
    }

    fn finish(&mut self, out: &mut Vec<MavMessage>) {
        out.push(ack(self.peer, MavMissionResult::MAV_MISSION_ACCEPTED));
        self.phase = Phase::Done;
        let items = self.items.iter().flatten().cloned().collect();
        self.result = Some(Ok(items));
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
        match msg {
            MavMessage::MISSION_COUNT(c)
                if self.phase == Phase::List
                    && for_us(c.target_system, c.target_component)
                    && is_mission(c.mission_type) =>
            {
                if self.list_sends == 1 {
                    self.rto.sample(now - self.list_sent_at);
                }
                self.last_progress = now;
                let n = usize::from(c.count);
                if n == 0 {
                    return self.finish(out);
                }
                self.items = vec![None; n];
                self.requested_at = vec![None; n];
                self.requests = vec![0; n];
                self.phase = Phase::Items;
                self.fill_window(now, out);
            }
            MavMessage::MISSION_ITEM_INT(it)
                if self.phase == Phase::Items
                    && for_us(it.target_system, it.target_component)
                    && is_mission(it.mission_type) =>
            {
                let i = usize::from(it.seq);
                if i >= self.items.len() || self.items[i].is_some() {
                    return;
                }
                if self.requests[i] == 1
                    && let Some(t) = self.requested_at[i]
                {
                    self.rto.sample(now - t);
                }
                self.rto.reset_backoff();
                self.items[i] = Some(it.clone());
                self.received += 1;
                self.last_progress = now;
                if self.received == self.items.len() {
                    return self.finish(out);
                }
                self.fill_window(now, out);
            }
            MavMessage::MISSION_ACK(a)
                if for_us(a.target_system, a.target_component)
                    && is_mission(a.mission_type)
                    && a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                    && a.mavtype != MavMissionResult::MAV_MISSION_INVALID_SEQUENCE =>
            {
                let e = match a.mavtype {
                    MavMissionResult::MAV_MISSION_OPERATION_CANCELLED => LinkError::Cancelled {
                        during: "the download".into(),
                    },
                    MavMissionResult::MAV_MISSION_DENIED => LinkError::Denied,
                    result => LinkError::Nack {
                        what: "the download".into(),
                        result,
                    },
                };
                self.fail(e)
            }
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
                    format!(
                        "item {missing} of {} never arrived ({} of {} received)",
                        self.items.len(),
                        self.received,
                        self.items.len()
                    )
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
            Phase::List => self.send_list(now, out),
            _ => {
                for seq in 0..self.next {
                    if self.items[usize::from(seq)].is_none() {
                        self.request(now, seq, out);
                    }
                }
                self.deadline = now + self.rto.current();
            }
        }
    }

    fn deadline(&self) -> Duration {
        self.deadline
    }

    fn poll(&mut self) -> Status<Self::Output> {
        match self.result.take() {
            Some(r) => Status::Done(r),
            None => Status::Busy,
        }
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
            let mut v = [Vehicle::new(VEHICLE, VehicleOptions::default())];
            v[0].mission = sim::mission(90);
            let run = sim::run(
                Download::new(VEHICLE, Timing::default()),
                &mut v,
                link,
                seed,
                Duration::from_secs(60),
            );
            let got = run.result.unwrap();
            crate::link::verify::compare(&sim::mission(90), &got).unwrap();
        }
    }

    #[test]
    fn empty_mission_and_silent_vehicle() {
        let mut v = [Vehicle::new(VEHICLE, VehicleOptions::default())];
        let run = sim::run(
            Download::new(VEHICLE, Timing::default()),
            &mut v,
            LinkModel::default(),
            1,
            Duration::from_secs(60),
        );
        assert!(run.result.unwrap().is_empty());
        let run = sim::run(
            Download::new(VEHICLE, Timing::default()),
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
