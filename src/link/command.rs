//! One MAVLink command (COMMAND_LONG) to the vehicle, by the command protocol: sent, sent again
//! with the confirmation counter incremented when no COMMAND_ACK comes within the timeout, up
//! to the timing's retries; done on the COMMAND_ACK for that command. A refusal carries the
//! autopilot's reason: the STATUSTEXT warnings it sent meanwhile (ArduPilot explains a failed
//! arm with "PreArm: ..." texts, queued, so they may come just after the ACK: a refusal waits
//! a moment for them).
//!
//! Sans-IO, as the mission transfers: fed messages and time, it returns what to send.

use super::transfer::{Peer, Progress, Status, Timing, Transfer, for_us, from_peer};
use super::{Autopilot, LinkError};
use mavlink::MavHeader;
use mavlink::dialects::common::{COMMAND_LONG_DATA, MavCmd, MavMessage, MavResult, MavSeverity};
use std::time::Duration;

/// How long a refusal waits for the STATUSTEXT that says why, when none came before it.
const REASON_WAIT: Duration = Duration::from_millis(400);

/// What the vehicle said to an accepted command: its texts meanwhile.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Accepted {
    pub texts: Vec<String>,
}

#[derive(Debug)]
pub struct Command {
    peer: Peer,
    command: MavCmd,
    params: [f32; 7],
    timing: Timing,
    confirmation: u8,
    /// The params of a resend, where they differ from the first send's.
    resend_params: Option<[f32; 7]>,
    sends: u32,
    deadline: Duration,
    texts: Vec<String>,
    refused: Option<MavResult>,
    done: Option<Result<Accepted, LinkError>>,
}

/// The command's MAVLink name without its prefix, e.g. `COMPONENT_ARM_DISARM`.
pub fn command_name(c: MavCmd) -> String {
    let s = format!("{c:?}");
    s.strip_prefix("MAV_CMD_").unwrap_or(&s).to_owned()
}

impl Command {
    pub fn new(peer: Peer, command: MavCmd, params: [f32; 7], timing: Timing) -> Self {
        Command {
            peer,
            command,
            params,
            timing,
            confirmation: 0,
            resend_params: None,
            sends: 0,
            deadline: Duration::ZERO,
            texts: Vec::new(),
            refused: None,
            done: None,
        }
    }

    /// MAV_CMD_COMPONENT_ARM_DISARM: arm (with the autopilot's checks) or disarm.
    pub fn arm(peer: Peer, arm: bool, timing: Timing) -> Self {
        let p1 = if arm { 1.0 } else { 0.0 };
        let p = [p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        Command::new(peer, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p, timing)
    }

    /// MAV_CMD_MISSION_START from the first item to the last (params 1 and 2 both 0).
    ///
    /// On PX4 a resend asks for item -1, "where it is": PX4's navigator makes param1 the current
    /// item whenever it is 0 or more (Navigator::run, set_current_mission_index), in flight
    /// too, so a start sent again because its COMMAND_ACK was lost would set a flying mission
    /// back to its first item. Commander takes -1 as a first item like any other. ArduPlane
    /// only switches to AUTO, which a repeat leaves alone (Plane::set_mode), so it gets the
    /// same command again.
    pub fn mission_start(peer: Peer, timing: Timing, autopilot: Autopilot) -> Self {
        let mut c = Command::new(peer, MavCmd::MAV_CMD_MISSION_START, [0.0; 7], timing);
        if autopilot == Autopilot::Px4 {
            c.resend_params = Some([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        }
        c
    }

    fn send(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let params = match self.resend_params {
            Some(p) if self.sends > 0 => p,
            _ => self.params,
        };
        let [param1, param2, param3, param4, param5, param6, param7] = params;
        out.push(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1,
            param2,
            param3,
            param4,
            param5,
            param6,
            param7,
            command: self.command,
            target_system: self.peer.system,
            target_component: self.peer.component,
            confirmation: self.confirmation,
        }));
        self.sends += 1;
        self.deadline = now + self.timing.timeout;
    }

    fn refusal(&self, result: MavResult) -> LinkError {
        let reason = if self.texts.is_empty() {
            "it sent no STATUSTEXT saying why".to_owned()
        } else {
            self.texts.join("; ")
        };
        LinkError::CommandRefused {
            command: command_name(self.command),
            result: format!("{result:?}"),
            reason,
        }
    }
}

impl Transfer for Command {
    type Output = Accepted;

    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.send(now, out);
    }

    fn on_message(
        &mut self,
        now: Duration,
        header: &MavHeader,
        msg: &MavMessage,
        _out: &mut Vec<MavMessage>,
    ) {
        if self.done.is_some() || header.system_id != u32::from(self.peer.system) {
            return;
        }
        match msg {
            // Warnings and worse: a pre-arm failure is CRITICAL on ArduPilot.
            MavMessage::STATUSTEXT(t)
                if (t.severity as u32) <= MavSeverity::MAV_SEVERITY_WARNING as u32 =>
            {
                let text = t.text.to_str().unwrap_or("").trim().to_owned();
                if !text.is_empty() {
                    self.texts.push(text);
                }
                if let Some(r) = self.refused {
                    self.done = Some(Err(self.refusal(r)));
                }
            }
            MavMessage::COMMAND_ACK(a)
                if a.command == self.command
                    && from_peer(header, self.peer)
                    && for_us(a.target_system, a.target_component) =>
            {
                match a.result {
                    MavResult::MAV_RESULT_ACCEPTED => {
                        self.done = Some(Ok(Accepted {
                            texts: std::mem::take(&mut self.texts),
                        }));
                    }
                    // Still working on it: wait, without counting a resend.
                    MavResult::MAV_RESULT_IN_PROGRESS => {
                        self.deadline = now + self.timing.timeout;
                    }
                    r if self.texts.is_empty() => {
                        self.refused = Some(r);
                        self.deadline = now + REASON_WAIT;
                    }
                    r => self.done = Some(Err(self.refusal(r))),
                }
            }
            _ => {}
        }
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.done.is_some() || now < self.deadline {
            return;
        }
        if let Some(r) = self.refused {
            self.done = Some(Err(self.refusal(r)));
            return;
        }
        if self.sends > self.timing.retries {
            self.done = Some(Err(LinkError::Timeout {
                step: format!("no COMMAND_ACK to {}", command_name(self.command)),
                retries: self.sends - 1,
            }));
            return;
        }
        // The command protocol: a resend carries the confirmation counter incremented.
        self.confirmation = self.confirmation.wrapping_add(1);
        self.send(now, out);
    }

    fn deadline(&self) -> Duration {
        self.deadline
    }

    fn poll(&mut self) -> Status<Accepted> {
        match self.done.take() {
            Some(r) => Status::Done(r),
            None => Status::Busy,
        }
    }

    fn progress(&self) -> Progress {
        Progress {
            done: usize::from(self.done.is_some()),
            total: 1,
        }
    }

    fn retries(&self) -> u32 {
        self.sends.saturating_sub(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{COMMAND_ACK_DATA, STATUSTEXT_DATA};

    const VEHICLE: Peer = Peer {
        system: 7,
        component: 1,
    };

    fn header() -> MavHeader {
        MavHeader {
            system_id: 7,
            component_id: 1,
            sequence: 0,
        }
    }

    fn ack(result: MavResult) -> MavMessage {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            result,
            target_system: 255,
            target_component: 190,
            ..Default::default()
        })
    }

    fn confirmations(out: &[MavMessage]) -> Vec<u8> {
        out.iter()
            .filter_map(|m| match m {
                MavMessage::COMMAND_LONG(c) => Some(c.confirmation),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn resends_count_the_confirmation_up_then_give_up() {
        let timing = Timing {
            retries: 2,
            ..Timing::default()
        };
        let mut c = Command::arm(VEHICLE, true, timing);
        let mut out = Vec::new();
        c.start(Duration::ZERO, &mut out);
        let mut t = Duration::ZERO;
        for _ in 0..3 {
            t = c.deadline();
            c.on_tick(t, &mut out);
        }
        assert_eq!(confirmations(&out), vec![0, 1, 2]);
        match c.poll() {
            Status::Done(Err(LinkError::Timeout { retries: 2, .. })) => {}
            other => panic!("{other:?} at {t:?}"),
        }
    }

    fn first_items(out: &[MavMessage]) -> Vec<f32> {
        out.iter()
            .filter_map(|m| match m {
                MavMessage::COMMAND_LONG(c) => Some(c.param1),
                _ => None,
            })
            .collect()
    }

    /// A start resent to PX4 must not set a flying mission back to item 0; ArduPilot's is the
    /// same command again.
    #[test]
    fn a_mission_start_resent_to_px4_asks_for_the_current_item() {
        for (autopilot, want) in [
            (Autopilot::Px4, vec![0.0, -1.0, -1.0]),
            (Autopilot::ArduPilot, vec![0.0, 0.0, 0.0]),
        ] {
            let mut c = Command::mission_start(VEHICLE, Timing::default(), autopilot);
            let mut out = Vec::new();
            c.start(Duration::ZERO, &mut out);
            for _ in 0..2 {
                let t = c.deadline();
                c.on_tick(t, &mut out);
            }
            assert_eq!(first_items(&out), want, "{autopilot:?}");
            assert_eq!(confirmations(&out), vec![0, 1, 2]);
        }
    }

    #[test]
    fn a_refusal_names_the_reason_sent_after_the_ack() {
        let mut c = Command::arm(VEHICLE, true, Timing::default());
        let mut out = Vec::new();
        c.start(Duration::ZERO, &mut out);
        c.on_message(
            Duration::from_millis(5),
            &header(),
            &ack(MavResult::MAV_RESULT_FAILED),
            &mut out,
        );
        assert!(matches!(c.poll(), Status::Busy));
        let text = MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_CRITICAL,
            text: "PreArm: Throttle below failsafe".into(),
            ..Default::default()
        });
        c.on_message(Duration::from_millis(9), &header(), &text, &mut out);
        match c.poll() {
            Status::Done(Err(e)) => {
                let s = e.to_string();
                assert!(s.contains("PreArm: Throttle below failsafe"), "{s}");
                assert!(s.contains("MAV_RESULT_FAILED"), "{s}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(confirmations(&out), vec![0]);
    }

    #[test]
    fn another_vehicles_ack_does_not_count() {
        let mut c = Command::arm(VEHICLE, true, Timing::default());
        let mut out = Vec::new();
        c.start(Duration::ZERO, &mut out);
        let other = MavHeader {
            system_id: 8,
            ..header()
        };
        c.on_message(
            Duration::from_millis(1),
            &other,
            &ack(MavResult::MAV_RESULT_ACCEPTED),
            &mut out,
        );
        assert!(matches!(c.poll(), Status::Busy));
        c.on_message(
            Duration::from_millis(2),
            &header(),
            &ack(MavResult::MAV_RESULT_ACCEPTED),
            &mut out,
        );
        assert!(matches!(c.poll(), Status::Done(Ok(_))));
    }
}
