//! Ask a vehicle what the pre-takeoff checks need to know before a mission goes to it: where it
//! is (its home, HOME_POSITION, asked for with MAV_CMD_REQUEST_MESSAGE; where a vehicle does not
//! answer that, the deprecated MAV_CMD_GET_HOME_POSITION; its GLOBAL_POSITION_INT as a last
//! resort) and the parameters that decide whether it flies the mission as planned
//! ([`Autopilot::limit_params`]), read one by one with PARAM_REQUEST_READ.
//!
//! A sans-IO machine like the transfers. Every request is sent again after the retransmit
//! timeout, [`TRIES`] times in all (a home request the vehicle acknowledged, as many times as
//! the link's retries allow: its answer was lost, not refused); a parameter the vehicle does
//! not have is never answered
//! (ArduPilot and PX4 stay silent), so the probe ends when everything was answered or tried
//! out. The round trips it measures seed the transfers' timers that follow.

use super::LinkError;
use super::autopilot::{Autopilot, Limit};
use super::transfer::{Peer, Progress, Rto, Status, Timing, Transfer, for_us, from_peer};
use mavlink::MavHeader;
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, MavCmd, MavMessage, MavResult, PARAM_REQUEST_READ_DATA,
};
use std::time::Duration;

/// Sends of each request before it counts as unanswered.
const TRIES: u32 = 3;

/// HOME_POSITION's message id, for MAV_CMD_REQUEST_MESSAGE.
const HOME_POSITION_ID: f32 = 242.0;

/// A position the vehicle reported: WGS84 degrees, metres above mean sea level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reported {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub alt_m: f64,
}

/// Where the position came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    Home,
    /// GLOBAL_POSITION_INT: where it is now, not its home.
    Position,
}

/// What the vehicle told about itself.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Facts {
    pub position: Option<(Reported, Source)>,
    /// The limits it reported, each with the parameter's name and value as read.
    pub limits: Vec<(Limit, String, f64)>,
    /// The limit parameters asked for and never answered.
    pub unanswered: Vec<String>,
    /// The slowest round trip seen (none before an answer).
    pub round_trip: Option<Duration>,
}

impl Facts {
    pub fn limit(&self, limit: Limit) -> Option<(&str, f64)> {
        self.limits
            .iter()
            .find(|(l, _, _)| *l == limit)
            .map(|(_, name, v)| (name.as_str(), *v))
    }
}

#[derive(Debug, Clone)]
struct Ask {
    name: &'static str,
    limit: Limit,
    scale: f64,
    sends: u32,
    sent_at: Duration,
    done: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Home {
    /// MAV_CMD_REQUEST_MESSAGE sent this many times.
    Requesting(u32),
    /// The vehicle refused it: MAV_CMD_GET_HOME_POSITION sent this many times.
    Deprecated(u32),
    /// Answered, or tried out.
    Done,
}

pub struct Probe {
    peer: Peer,
    rto: Rto,
    asks: Vec<Ask>,
    home: Home,
    home_sent_at: Duration,
    facts: Facts,
    deadline: Duration,
    slowest: Duration,
    result: Option<Result<Facts, LinkError>>,
    retries: u32,
    /// The link's retries, which set how often a home request goes ([`Probe::home_tries`]).
    link_retries: u32,
    /// The vehicle acknowledged the home request being made.
    home_acked: bool,
}

impl Probe {
    pub fn new(peer: Peer, autopilot: Autopilot, timing: Timing) -> Self {
        let asks = autopilot
            .limit_params()
            .iter()
            .flat_map(|p| {
                p.names.iter().map(|&name| Ask {
                    name,
                    limit: p.limit,
                    scale: p.scale,
                    sends: 0,
                    sent_at: Duration::ZERO,
                    done: false,
                })
            })
            .collect();
        Probe {
            peer,
            rto: Rto::new(timing),
            asks,
            home: Home::Requesting(0),
            home_sent_at: Duration::ZERO,
            facts: Facts::default(),
            deadline: Duration::ZERO,
            slowest: Duration::ZERO,
            result: None,
            retries: 0,
            link_retries: timing.retries,
            home_acked: false,
        }
    }

    /// How many sends the home request being made gets: once the vehicle acknowledged it (it
    /// takes the command, so its HOME_POSITION was lost), the link's retries + 1; before, half
    /// that, then the next way of asking. [`TRIES`] at least: with the spec's five retries an
    /// old vehicle that ignores MAV_CMD_REQUEST_MESSAGE is asked the old way after three.
    fn home_tries(&self) -> u32 {
        let tries = if self.home_acked {
            self.link_retries + 1
        } else {
            self.link_retries.div_ceil(2)
        };
        tries.max(TRIES)
    }

    fn command(&self, command: MavCmd, param1: f32, confirmation: u8) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1,
            command,
            target_system: self.peer.system,
            target_component: self.peer.component,
            confirmation,
            ..Default::default()
        })
    }

    fn send_home(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let msg = match &mut self.home {
            Home::Requesting(n) => {
                *n += 1;
                let c = (*n - 1) as u8;
                self.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, HOME_POSITION_ID, c)
            }
            #[allow(deprecated)] // what vehicles that predate REQUEST_MESSAGE answer
            Home::Deprecated(n) => {
                *n += 1;
                let c = (*n - 1) as u8;
                self.command(MavCmd::MAV_CMD_GET_HOME_POSITION, 0.0, c)
            }
            Home::Done => return,
        };
        self.home_sent_at = now;
        out.push(msg);
    }

    fn send_param(&mut self, i: usize, now: Duration, out: &mut Vec<MavMessage>) {
        let a = &mut self.asks[i];
        a.sends += 1;
        a.sent_at = now;
        out.push(MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: self.peer.system,
            target_component: self.peer.component,
            param_id: a.name.into(),
        }));
    }

    fn answered(&mut self, rtt: Duration) {
        self.rto.sample(rtt);
        self.slowest = self.slowest.max(rtt);
        self.facts.round_trip = Some(self.slowest);
    }

    fn home_done(&mut self) {
        self.home = Home::Done;
    }

    fn finish_if_done(&mut self) {
        if self.home == Home::Done && self.asks.iter().all(|a| a.done) {
            let mut facts = std::mem::take(&mut self.facts);
            // Of two names for one limit (ArduPlane's old and new), the first answered stands.
            let mut seen = Vec::new();
            facts.limits.retain(|(l, _, _)| {
                let first = !seen.contains(l);
                seen.push(*l);
                first
            });
            facts.unanswered.retain(|name| {
                let limit = self.asks.iter().find(|a| a.name == name).map(|a| a.limit);
                !limit.is_some_and(|l| seen.contains(&l))
            });
            self.result = Some(Ok(facts));
        }
    }

    fn arm(&mut self, now: Duration) {
        self.deadline = now + self.rto.current();
    }
}

impl Transfer for Probe {
    type Output = Facts;

    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.send_home(now, out);
        for i in 0..self.asks.len() {
            self.send_param(i, now, out);
        }
        self.arm(now);
    }

    fn on_message(
        &mut self,
        now: Duration,
        header: &MavHeader,
        msg: &MavMessage,
        out: &mut Vec<MavMessage>,
    ) {
        if self.result.is_some() || !from_peer(header, self.peer) {
            return;
        }
        match msg {
            MavMessage::HOME_POSITION(h) if self.home != Home::Done => {
                self.answered(now - self.home_sent_at);
                self.facts.position = Some((
                    Reported {
                        lat_deg: f64::from(h.latitude) / 1e7,
                        lon_deg: f64::from(h.longitude) / 1e7,
                        alt_m: f64::from(h.altitude) / 1e3,
                    },
                    Source::Home,
                ));
                self.home_done();
            }
            #[allow(deprecated)]
            MavMessage::COMMAND_ACK(a)
                if for_us(a.target_system, a.target_component)
                    && matches!(
                        a.command,
                        MavCmd::MAV_CMD_REQUEST_MESSAGE | MavCmd::MAV_CMD_GET_HOME_POSITION
                    ) =>
            {
                let refused = !matches!(
                    a.result,
                    MavResult::MAV_RESULT_ACCEPTED | MavResult::MAV_RESULT_IN_PROGRESS
                );
                match self.home {
                    Home::Requesting(_) if refused => {
                        self.home = Home::Deprecated(0);
                        self.home_acked = false;
                        self.send_home(now, out);
                    }
                    Home::Deprecated(_) if refused => self.home_done(),
                    Home::Requesting(_) | Home::Deprecated(_) => self.home_acked = true,
                    Home::Done => {}
                }
            }
            MavMessage::GLOBAL_POSITION_INT(p) if self.facts.position.is_none() => {
                // Kept only until the vehicle says where its home is.
                let reported = Reported {
                    lat_deg: f64::from(p.lat) / 1e7,
                    lon_deg: f64::from(p.lon) / 1e7,
                    alt_m: f64::from(p.alt) / 1e3,
                };
                if p.lat != 0 || p.lon != 0 {
                    self.facts.position = Some((reported, Source::Position));
                }
            }
            MavMessage::PARAM_VALUE(v) => {
                let Ok(name) = v.param_id.to_str() else {
                    return;
                };
                if let Some(i) = self.asks.iter().position(|a| !a.done && a.name == name) {
                    let rtt = now - self.asks[i].sent_at;
                    self.answered(rtt);
                    let a = &mut self.asks[i];
                    a.done = true;
                    let value = f64::from(v.param_value) * a.scale;
                    self.facts.limits.push((a.limit, a.name.to_owned(), value));
                }
            }
            _ => {}
        }
        self.finish_if_done();
    }

    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        if self.result.is_some() || now < self.deadline {
            return;
        }
        self.rto.back_off();
        match self.home {
            Home::Requesting(n) | Home::Deprecated(n) if n >= self.home_tries() => {
                if let Home::Requesting(_) = self.home {
                    self.home = Home::Deprecated(0);
                    self.home_acked = false;
                    self.send_home(now, out);
                } else {
                    self.home_done();
                }
            }
            Home::Done => {}
            _ => {
                self.retries += 1;
                self.send_home(now, out);
            }
        }
        for i in 0..self.asks.len() {
            let a = &self.asks[i];
            if a.done {
                continue;
            }
            if a.sends >= TRIES {
                let name = a.name.to_owned();
                self.asks[i].done = true;
                self.facts.unanswered.push(name);
            } else {
                self.retries += 1;
                self.send_param(i, now, out);
            }
        }
        self.arm(now);
        self.finish_if_done();
    }

    fn deadline(&self) -> Duration {
        self.deadline
    }

    fn poll(&mut self) -> Status<Facts> {
        Status::take(&mut self.result)
    }

    fn progress(&self) -> Progress {
        Progress {
            done: self.asks.iter().filter(|a| a.done).count(),
            total: self.asks.len(),
        }
    }

    fn retries(&self) -> u32 {
        self.retries
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::sim::{self, Kind, LinkModel, VEHICLE, Vehicle, VehicleOptions};

    fn probe(kind: Kind, opts: VehicleOptions, link: LinkModel, seed: u64) -> (Facts, Duration) {
        let autopilot = kind.autopilot();
        let mut v = [Vehicle::new(VEHICLE, VehicleOptions { kind, ..opts })];
        let run = sim::run(
            Probe::new(VEHICLE, autopilot, Timing::default()),
            &mut v,
            link,
            seed,
            Duration::from_secs(60),
        );
        (run.result.unwrap(), run.elapsed)
    }

    #[test]
    fn home_and_limits_are_read_and_old_names_stand_in_for_new_ones() {
        let opts = VehicleOptions {
            home: Some((-353_632_620, 1_491_652_370, 584_000)),
            // An ArduPlane before 4.5: the old names, in their old units.
            params: vec![
                ("ARSPD_FBW_MAX", 30.0),
                ("TRIM_ARSPD_CM", 2200.0),
                ("LIM_ROLL_CD", 4500.0),
            ],
            ..Default::default()
        };
        for seed in 0..5 {
            let (facts, _) = probe(
                Kind::ArduPilot,
                opts.clone(),
                LinkModel {
                    loss: 0.2,
                    ..Default::default()
                },
                seed,
            );
            let (home, source) = facts.position.unwrap();
            assert_eq!(source, Source::Home);
            assert!((home.lat_deg + 35.363_262).abs() < 1e-9 && (home.alt_m - 584.0).abs() < 1e-9);
            assert_eq!(
                facts.limit(Limit::AirspeedMax),
                Some(("ARSPD_FBW_MAX", 30.0))
            );
            assert_eq!(
                facts.limit(Limit::AirspeedCruise),
                Some(("TRIM_ARSPD_CM", 22.0))
            );
            assert_eq!(facts.limit(Limit::BankMax), Some(("LIM_ROLL_CD", 45.0)));
            // WP_RADIUS exists under no name here; the limits found under their old names are
            // not reported missing.
            assert_eq!(
                facts.unanswered,
                vec!["WP_RADIUS".to_owned()],
                "seed {seed}"
            );
        }
    }

    #[test]
    fn a_vehicle_that_answers_nothing_ends_the_probe_within_its_tries() {
        let (facts, elapsed) = probe(
            Kind::Px4,
            VehicleOptions::default(),
            LinkModel::default(),
            1,
        );
        assert_eq!(facts.position, None);
        assert_eq!(facts.unanswered.len(), Autopilot::Px4.limit_params().len());
        assert!(elapsed < Duration::from_secs(3), "{elapsed:?}");
    }

    #[test]
    fn a_home_request_the_vehicle_takes_is_asked_again_until_its_answer_comes() {
        // A link losing 30 % each way and the link's retries raised to 20, as an operator on a
        // bad radio would: a request and its answer both pass with 0.49.
        let link = LinkModel {
            loss: 0.3,
            ..Default::default()
        };
        let timing = Timing {
            retries: 20,
            ..Timing::default()
        };
        let mut unknown = 0;
        for seed in 0..300 {
            let opts = VehicleOptions {
                home: Some((-353_632_620, 1_491_652_370, 584_000)),
                ..VehicleOptions::like(Kind::ArduPilot)
            };
            let mut v = [Vehicle::new(VEHICLE, opts)];
            let probe = Probe::new(VEHICLE, Kind::ArduPilot.autopilot(), timing);
            let run = sim::run(probe, &mut v, link, seed, Duration::from_secs(120));
            unknown += usize::from(run.result.unwrap().position.is_none());
        }
        // Asked three times whatever the retries, 38 of the 300 probes learned no home (the
        // vehicle took a request, its answer was lost, and the probe had moved on).
        assert!(unknown <= 2, "{unknown} of 300 probes learned no home");
    }
}
