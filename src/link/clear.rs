//! Clear: MISSION_CLEAR_ALL for the flight plan (fence and rally are left alone), resent until
//! MISSION_ACK comes back. Clearing twice is harmless, so resending is always safe.
//!
//! A busy vehicle is waited for: PX4 ignores a clear while a transfer is open (it stays so for
//! up to 5 s after a download that missed its final ACK, `handle_mission_clear_all`), which
//! the resends outlast, and ArduPilot answers ERROR during an upload: an ERROR is tried again
//! after the spec's timeout, `retries` times.

use super::LinkError;
use super::transfer::{
    Peer, Progress, Rto, Status, Timing, Transfer, for_us, from_peer, is_mission,
};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    MISSION_CLEAR_ALL_DATA, MavMessage, MavMissionResult, MavMissionType,
};
use std::time::Duration;

pub struct Clear {
    peer: Peer,
    timing: Timing,
    rto: Rto,
    started: Duration,
    deadline: Duration,
    retries: u32,
    busy: u32,
    done: bool,
    result: Option<Result<(), LinkError>>,
}

impl Clear {
    pub fn new(peer: Peer, timing: Timing) -> Self {
        Clear {
            peer,
            timing,
            rto: Rto::new(timing),
            started: Duration::ZERO,
            deadline: Duration::ZERO,
            retries: 0,
            busy: 0,
            done: false,
            result: None,
        }
    }

    fn send(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        out.push(MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        self.deadline = now + self.rto.current();
    }

    fn end(&mut self, result: Result<(), LinkError>) {
        self.done = true;
        self.result = Some(result);
    }
}

impl Transfer for Clear {
    type Output = ();

    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.started = now;
        self.send(now, out);
    }

    fn on_message(
        &mut self,
        now: Duration,
        header: &MavHeader,
        msg: &MavMessage,
        _out: &mut Vec<MavMessage>,
    ) {
        if self.done || !from_peer(header, self.peer) {
            return;
        }
        if let MavMessage::MISSION_ACK(a) = msg
            && for_us(a.target_system, a.target_component)
            && is_mission(a.mission_type)
        {
            match a.mavtype {
                MavMissionResult::MAV_MISSION_ACCEPTED => self.end(Ok(())),
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE => {}
                MavMissionResult::MAV_MISSION_DENIED => self.end(Err(LinkError::Denied)),
                MavMissionResult::MAV_MISSION_ERROR if self.busy < self.timing.retries => {
                    self.busy += 1;
                    self.started = now;
                    self.deadline = now + self.timing.timeout;
                }
                result => self.end(Err(LinkError::Nack {
                    what: "MISSION_CLEAR_ALL".into(),
                    result,
                })),
            }
        }
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.done || now < self.deadline {
            return;
        }
        if now.saturating_sub(self.started) >= self.timing.give_up_after() {
            return self.end(Err(LinkError::Timeout {
                step: "MISSION_CLEAR_ALL was never acknowledged".into(),
                retries: self.retries,
            }));
        }
        self.retries += 1;
        self.rto.back_off();
        self.send(now, out);
    }

    fn deadline(&self) -> Duration {
        self.deadline
    }

    fn poll(&mut self) -> Status<()> {
        Status::take(&mut self.result)
    }

    fn progress(&self) -> Progress {
        Progress {
            done: usize::from(self.done),
            total: 1,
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
    fn clear_survives_loss_and_empties_the_vehicle() {
        let link = LinkModel {
            loss: 0.3,
            ..Default::default()
        };
        for seed in 0..10 {
            let mut v = [Vehicle::new(VEHICLE, VehicleOptions::default())];
            v[0].mission = sim::mission(5);
            let run = sim::run(
                Clear::new(VEHICLE, Timing::default()),
                &mut v,
                link,
                seed,
                Duration::from_secs(60),
            );
            run.result.unwrap();
            assert!(v[0].mission.is_empty());
        }
    }
}
