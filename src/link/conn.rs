//! The tokio driver: one `mavlink` crate UDP connection to one vehicle, a ground-station
//! heartbeat at 1 Hz, and a loop that feeds a [`Transfer`] with what arrives and with its
//! deadlines. All protocol decisions live in the transfer machines.

use super::LinkError;
use super::autopilot::Autopilot;
use super::signing::SigningKey;
use super::timer::DeadlineTimer;
use super::transfer::{GCS, Peer, Progress, Status, Transfer};
use mavlink::dialects::common::{
    HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
};
use mavlink::{AsyncMavConnection, MavHeader, SigningConfig};
use std::time::Duration;
use tokio::time::{Instant, sleep_until};

const HEARTBEAT_PERIOD: Duration = Duration::from_secs(1);

/// A vehicle found by its heartbeat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    pub peer: Peer,
    pub autopilot: Autopilot,
}

pub struct Link {
    conn: mavlink::AsyncConnection<MavMessage>,
    url: String,
    origin: Instant,
    next_heartbeat: Instant,
    signed: bool,
    timer: DeadlineTimer,
}

fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

impl Link {
    /// Open `url` (`udpin:HOST:PORT` to listen for a vehicle, `udpout:HOST:PORT` to reach one).
    /// With a key, everything sent is signed and unsigned or wrongly signed messages are dropped.
    pub async fn open(url: &str, key: Option<&SigningKey>) -> Result<Self, LinkError> {
        let mut conn = mavlink::connect_async::<MavMessage>(url)
            .await
            .map_err(|source| LinkError::Connect {
                url: url.to_owned(),
                source,
            })?;
        if let Some(k) = key {
            conn.setup_signing(Some(SigningConfig::new(k.0, 0, true, false)));
        }
        let now = Instant::now();
        Ok(Link {
            conn,
            url: url.to_owned(),
            origin: now,
            next_heartbeat: now,
            signed: key.is_some(),
            timer: DeadlineTimer::new(),
        })
    }

    fn now(&self) -> Duration {
        Instant::now() - self.origin
    }

    async fn send(&self, msg: &MavMessage) -> Result<(), LinkError> {
        let header = MavHeader {
            system_id: u32::from(GCS.system),
            component_id: GCS.component,
            sequence: 0,
        };
        self.conn
            .send(&header, msg)
            .await
            .map(|_| ())
            .map_err(|e| LinkError::Send(format!("{}: {e}", self.url)))
    }

    async fn heartbeat_if_due(&mut self) -> Result<(), LinkError> {
        if Instant::now() >= self.next_heartbeat {
            self.next_heartbeat = Instant::now() + HEARTBEAT_PERIOD;
            self.send(&gcs_heartbeat()).await?;
        }
        Ok(())
    }

    /// Wait for the autopilot's heartbeat: from `sysid` if given, else from the first vehicle
    /// heard. Our own heartbeat goes out meanwhile, so a vehicle listening on `udpin` learns
    /// where we are. The heartbeat says which autopilot it is.
    pub async fn find_vehicle(
        &mut self,
        sysid: Option<u8>,
        within: Duration,
    ) -> Result<Found, LinkError> {
        let give_up = Instant::now() + within;
        let mut others: Vec<u32> = Vec::new();
        loop {
            self.heartbeat_if_due().await?;
            tokio::select! {
                r = self.conn.recv() => {
                    let (h, msg) = r.map_err(|e| LinkError::Receive(format!("{}: {e}", self.url)))?;
                    // The autopilot, not a camera or gimbal of the same system, nor a GCS.
                    if let MavMessage::HEARTBEAT(hb) = msg
                        && hb.mavtype != MavType::MAV_TYPE_GCS
                        && hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
                    {
                        let autopilot = Autopilot::from_heartbeat(hb.autopilot);
                        match sysid {
                            None => if let (Ok(system), c) = (u8::try_from(h.system_id), h.component_id) {
                                return Ok(Found { peer: Peer { system, component: c }, autopilot });
                            },
                            Some(s) if h.system_id == u32::from(s) => {
                                let peer = Peer { system: s, component: h.component_id };
                                return Ok(Found { peer, autopilot });
                            }
                            Some(_) => if !others.contains(&h.system_id) {
                                others.push(h.system_id);
                            },
                        }
                    }
                }
                _ = sleep_until(self.next_heartbeat) => {}
                _ = sleep_until(give_up) => {
                    let who = match sysid {
                        Some(s) => format!("system {s}"),
                        None => "any vehicle".to_owned(),
                    };
                    let hint = if !others.is_empty() {
                        " (heard other system ids: the fleet file's sysid or endpoint is wrong)"
                    } else if self.signed {
                        " (signing is on: an unsigned or differently keyed vehicle is not heard)"
                    } else {
                        ""
                    };
                    let who = if others.is_empty() { who } else { format!("{who} (heard {others:?})") };
                    return Err(LinkError::NoHeartbeat {
                        who,
                        url: self.url.clone(),
                        seconds: within.as_secs_f64(),
                        hint,
                    });
                }
            }
        }
    }

    /// The next message from anyone, or `None` once `until` has passed; our heartbeat goes out
    /// meanwhile. For watching a vehicle between transfers.
    pub async fn next_message(
        &mut self,
        until: Instant,
    ) -> Result<Option<(MavHeader, MavMessage)>, LinkError> {
        loop {
            self.heartbeat_if_due().await?;
            if Instant::now() >= until {
                return Ok(None);
            }
            tokio::select! {
                biased;
                r = self.conn.recv() => {
                    let (h, msg) = r.map_err(|e| LinkError::Receive(format!("{}: {e}", self.url)))?;
                    return Ok(Some((h, msg)));
                }
                _ = sleep_until(self.next_heartbeat) => {}
                _ = sleep_until(until) => return Ok(None),
            }
        }
    }

    /// Run a transfer to its end, reporting progress whenever it changes. Returns the result
    /// and the resends it took.
    pub async fn run<T: Transfer>(
        &mut self,
        transfer: T,
        on_progress: &mut (dyn FnMut(Progress) + Send),
    ) -> (Result<T::Output, LinkError>, u32) {
        self.run_seeing(transfer, on_progress, &mut |_, _| {}).await
    }

    /// [`Link::run`], handing every message received meanwhile to `on_message` as well: what a
    /// vehicle reports while a command waits for its answer (the first items of a mission that
    /// started while its COMMAND_ACK was lost) is not lost to its telemetry.
    pub async fn run_seeing<T: Transfer>(
        &mut self,
        mut transfer: T,
        on_progress: &mut (dyn FnMut(Progress) + Send),
        on_message: &mut (dyn FnMut(&MavHeader, &MavMessage) + Send),
    ) -> (Result<T::Output, LinkError>, u32) {
        let r = self.drive(&mut transfer, on_progress, on_message).await;
        (r, transfer.retries())
    }

    async fn drive<T: Transfer>(
        &mut self,
        transfer: &mut T,
        on_progress: &mut (dyn FnMut(Progress) + Send),
        on_message: &mut (dyn FnMut(&MavHeader, &MavMessage) + Send),
    ) -> Result<T::Output, LinkError> {
        let mut out = Vec::new();
        transfer.start(self.now(), &mut out);
        let mut shown = None;
        loop {
            for m in out.drain(..) {
                tracing::trace!(url = %self.url, t = self.now().as_secs_f64(), "send {m:?}");
                self.send(&m).await?;
            }
            if let Status::Done(r) = transfer.poll() {
                return r;
            }
            let p = transfer.progress();
            if shown != Some(p) {
                shown = Some(p);
                on_progress(p);
            }
            self.heartbeat_if_due().await?;
            // Checked here too, not only in the select: a steady stream of incoming messages
            // (telemetry, a flood of duplicates) must not starve the transfer's timers.
            if self.now() >= transfer.deadline() {
                transfer.on_tick(self.now(), &mut out);
                continue;
            }
            let deadline = self.origin + transfer.deadline();
            tokio::select! {
                biased;
                r = self.conn.recv() => {
                    let (h, msg) = r.map_err(|e| LinkError::Receive(format!("{}: {e}", self.url)))?;
                    tracing::trace!(url = %self.url, t = self.now().as_secs_f64(), "recv {msg:?}");
                    transfer.on_message(self.now(), &h, &msg, &mut out);
                    on_message(&h, &msg);
                }
                _ = self.timer.sleep_until(deadline) => transfer.on_tick(self.now(), &mut out),
                _ = sleep_until(self.next_heartbeat) => {}
            }
        }
    }
}
