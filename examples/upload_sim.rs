//! The upload machine on the in-memory link of `sortie::link::sim`, on simulated time: mean
//! time, items sent per mission item and restarts over seeds, per window and link. A quick
//! way to see what a change to the machine does before the UDP benchmark.
//!
//!     cargo run --release --example upload_sim [ITEMS [SEEDS]]

use mavlink::dialects::common::MavMessage;
use sortie::link::Timing;
use sortie::link::sim::{self, Kind, LinkModel, VEHICLE, Vehicle, VehicleOptions};
use sortie::link::upload::{Pace, Upload};
use std::time::Duration;

mod common;

fn main() {
    let (n, seeds) = common::items_and_seeds("upload_sim");
    let items = sim::mission(n);
    // A vehicle that takes time over each message and pauses now and then, as the Python mock
    // does, one like the fast vehicle over loopback, and the slow one as close as the mock is
    // on loopback (its idle round trip is about 150 µs, most of it its own 85 µs).
    let slow = LinkModel {
        service: Duration::from_micros(90),
        stall: Some((150, Duration::from_millis(5))),
        ..Default::default()
    };
    let loopback = LinkModel::loopback_like(0.0);
    let mocklike = LinkModel::mock_like(0.0);
    // A mock sharing two cores with others: it stalls often and long.
    let stalling = LinkModel {
        stall: Some((40, Duration::from_millis(20))),
        ..mocklike
    };
    let relay_like = LinkModel {
        latency: Duration::from_micros(250),
        loss: std::env::var("UPLOAD_SIM_LOSS")
            .ok()
            .and_then(|l| l.parse().ok())
            .unwrap_or(0.2),
        ..mocklike
    };
    // ArduPilot answers a wrong seq with INVALID_SEQUENCE only and asks with MISSION_REQUEST.
    let ardupilot = VehicleOptions {
        quiet_invalid_sequence: true,
        old_requests: true,
        nack_idle_items: true,
        ..Default::default()
    };
    let links = [
        ("lossless", LinkModel::default(), VehicleOptions::default()),
        (
            "20% loss",
            LinkModel {
                loss: 0.2,
                ..Default::default()
            },
            VehicleOptions::default(),
        ),
        (
            "20% loss, ArduPilot",
            LinkModel {
                loss: 0.2,
                ..Default::default()
            },
            ardupilot.clone(),
        ),
        (
            "20% loss, 10% dup, 0.2 ms jitter",
            LinkModel {
                loss: 0.2,
                duplicate: 0.1,
                jitter: Duration::from_micros(200),
                ..Default::default()
            },
            VehicleOptions::default(),
        ),
        (
            "slow vehicle: 90 µs a message, 5 ms pause every 150",
            slow,
            VehicleOptions::default(),
        ),
        (
            "slow vehicle, 20% loss",
            LinkModel { loss: 0.2, ..slow },
            VehicleOptions::default(),
        ),
        (
            "loopback-like: 40 µs each way, 5 µs a message",
            loopback,
            VehicleOptions::default(),
        ),
        (
            "loopback-like, 20% loss",
            LinkModel {
                loss: 0.2,
                ..loopback
            },
            VehicleOptions::default(),
        ),
        (
            "mock-like: 30 µs each way, 85 µs a message, 5 ms pause every 150",
            mocklike,
            VehicleOptions::default(),
        ),
        (
            "mock-like, 20% loss",
            LinkModel {
                loss: 0.2,
                ..mocklike
            },
            VehicleOptions::default(),
        ),
        (
            "mock-like, 20% loss, ArduPilot (as the mock now)",
            LinkModel {
                loss: 0.2,
                ..mocklike
            },
            ardupilot.clone(),
        ),
        (
            "slow vehicle, 20% loss, ArduPilot",
            LinkModel { loss: 0.2, ..slow },
            ardupilot.clone(),
        ),
        (
            "stalling: mock-like, 20 ms pause every 40, ArduPilot",
            stalling,
            ardupilot.clone(),
        ),
        (
            "radio-like: 20 ms each way, 20% loss, ArduPilot",
            LinkModel {
                latency: Duration::from_millis(20),
                loss: 0.2,
                ..Default::default()
            },
            ardupilot.clone(),
        ),
        (
            "mock-like, 20% loss, PX4",
            LinkModel {
                loss: 0.2,
                ..mocklike
            },
            VehicleOptions {
                kind: Kind::Px4,
                ..Default::default()
            },
        ),
        (
            "mock-like, 20% loss, MAVSDK",
            LinkModel {
                loss: 0.2,
                ..mocklike
            },
            VehicleOptions {
                kind: Kind::Mavsdk,
                ..Default::default()
            },
        ),
        // As `bench/vehicles_bench.py` runs a lossy row: the mock behind the Python relay, whose
        // two hops add about a quarter of a millisecond each way.
        (
            "relay-like: mock-like, 0.25 ms each way, 20% loss, ArduPilot",
            relay_like,
            ardupilot.clone(),
        ),
        (
            "relay-like, PX4",
            relay_like,
            VehicleOptions {
                kind: Kind::Px4,
                ..Default::default()
            },
        ),
        (
            "relay-like, MAVSDK",
            relay_like,
            VehicleOptions {
                kind: Kind::Mavsdk,
                ..Default::default()
            },
        ),
    ];
    // UPLOAD_SIM_TRACE=LINK,WINDOW,SEED traces that one run (LINK is the row's index).
    if let Some(spec) = env_list::<u64>("UPLOAD_SIM_TRACE") {
        let (row, window, seed) = match spec[..] {
            [row, window, seed] if (row as usize) < links.len() => (row as usize, window, seed),
            _ => {
                eprintln!(
                    "UPLOAD_SIM_TRACE=ROW,WINDOW,SEED, ROW below {}",
                    links.len()
                );
                std::process::exit(2);
            }
        };
        let (name, link, vopts) = links[row].clone();
        let timing = Timing {
            upload_window: window as u16,
            ..probed(&link)
        };
        let mut veh = [Vehicle::new(VEHICLE, vopts)];
        let up = Watched::new(
            Upload::new(VEHICLE, &items, timing, pace(window as u16)).unwrap(),
            usize::MAX,
            true,
        );
        let run = sim::run(up, &mut veh, link, seed, Duration::from_secs(600));
        eprintln!("{name}: {:?} in {:?}", run.result, run.elapsed);
        return;
    }
    println!("{n} items, {seeds} seeds, latency 0.3 ms each way unless said");
    println!("| link | window | median s | max s | items sent / item | restarts | failed |");
    println!("|---|---|---|---|---|---|---|");
    // UPLOAD_SIM_ROWS=4,5 runs only those rows.
    let rows = env_list::<usize>("UPLOAD_SIM_ROWS");
    // UPLOAD_SIM_WINDOWS=2,3,8 tries those windows.
    let windows = env_list::<u16>("UPLOAD_SIM_WINDOWS").unwrap_or_else(|| vec![1, 4, 8, 16]);
    for (row, (name, link, vopts)) in links.into_iter().enumerate() {
        if rows.as_ref().is_some_and(|r| !r.contains(&row)) {
            continue;
        }
        for &window in &windows {
            let timing = Timing {
                upload_window: window,
                ..probed(&link)
            };
            let (mut times, mut sent, mut restarts, mut failed) = (Vec::new(), 0, 0, 0);
            for seed in 0..seeds {
                let mut v = [Vehicle::new(VEHICLE, vopts.clone())];
                let up = match Upload::new(VEHICLE, &items, timing, pace(window)) {
                    Ok(u) => Watched::new(u, FLOOD * n, false),
                    Err(e) => panic!("{e}"),
                };
                let run = sim::run(up, &mut v, link, seed, Duration::from_secs(600));
                times.push(run.elapsed.as_secs_f64());
                sent += run.items_sent();
                match run.result {
                    Ok(r) => restarts += r.restarts,
                    Err(e) => {
                        failed += 1;
                        if std::env::var_os("UPLOAD_SIM_ERRORS").is_some() {
                            eprintln!("{name}, window {window}, seed {seed}: {e}");
                        }
                    }
                }
            }
            times.sort_by(f64::total_cmp);
            println!(
                "| {name} | {window} | {:.3} | {:.3} | {:.2} | {restarts} | {failed} |",
                times[times.len() / 2],
                times[times.len() - 1],
                sent as f64 / (n as f64 * seeds as f64)
            );
        }
    }
}

/// The timing `sortie upload` gives a transfer: its timers start from the round trip the
/// vehicle probe measured (here the link's idle one), not the spec's 250 ms.
fn probed(link: &LinkModel) -> Timing {
    Timing {
        measured_rtt: Some(link.idle_round_trip()),
        ..Timing::default()
    }
}

/// Window 1 is the spec's pace; wider ones pipeline.
fn pace(window: u16) -> Pace {
    if window <= 1 {
        Pace::spec()
    } else {
        Pace::pipelined(window)
    }
}

/// A comma-separated list of numbers in an environment variable (what does not parse is
/// skipped).
fn env_list<T: std::str::FromStr>(name: &str) -> Option<Vec<T>> {
    let v = std::env::var(name).ok()?;
    Some(v.split(',').filter_map(|x| x.trim().parse().ok()).collect())
}

/// Item copies per mission item after which a run counts as failed (flooded). A machine
/// that floods a slow vehicle keeps thousands of copies in flight, and the simulated link,
/// which scans them for every message, would take hours of real time to reach its limit.
const FLOOD: usize = 50;

/// The machine under watch: ends the run, failed, once it has sent `cap` item copies, and
/// with `trace` logs what it is fed and sends (UPLOAD_SIM_TRACE).
pub struct Watched<T> {
    inner: T,
    cap: usize,
    sent: usize,
    trace: bool,
    last_fed: Duration,
}

impl<T> Watched<T> {
    pub fn new(inner: T, cap: usize, trace: bool) -> Self {
        Watched {
            inner,
            cap,
            sent: 0,
            trace,
            last_fed: Duration::ZERO,
        }
    }

    /// Count (and trace) what the machine just sent.
    fn sent(&mut self, now: Duration, out: &[MavMessage]) {
        for m in out {
            if matches!(m, MavMessage::MISSION_ITEM_INT(_)) {
                self.sent += 1;
            }
            if self.trace {
                eprintln!("{:.6}    -> {}", now.as_secs_f64(), short(m));
            }
        }
    }
}

impl<T: sortie::link::transfer::Transfer> sortie::link::transfer::Transfer for Watched<T> {
    type Output = T::Output;
    fn start(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        self.inner.start(now, out);
        self.sent(now, out);
    }
    fn on_message(
        &mut self,
        now: Duration,
        h: &mavlink::MavHeader,
        msg: &MavMessage,
        out: &mut Vec<MavMessage>,
    ) {
        if self.trace {
            if now - self.last_fed > Duration::from_millis(20) {
                eprintln!("--- gap {:?}", now - self.last_fed);
            }
            eprintln!("{:.6} <- {}", now.as_secs_f64(), short(msg));
        }
        self.last_fed = now;
        let before = out.len();
        self.inner.on_message(now, h, msg, out);
        self.sent(now, &out[before..]);
    }
    fn on_tick(&mut self, now: Duration, out: &mut Vec<MavMessage>) {
        let before = out.len();
        self.inner.on_tick(now, out);
        if self.trace && out.len() > before {
            eprintln!("{:.6} tick", now.as_secs_f64());
        }
        self.sent(now, &out[before..]);
    }
    fn deadline(&self) -> Duration {
        self.inner.deadline()
    }
    fn poll(&mut self) -> sortie::link::transfer::Status<T::Output> {
        if self.sent > self.cap {
            return sortie::link::transfer::Status::Done(Err(sortie::link::LinkError::Protocol(
                format!("flooded: {} item copies sent", self.sent),
            )));
        }
        self.inner.poll()
    }
    fn progress(&self) -> sortie::link::Progress {
        self.inner.progress()
    }
    fn retries(&self) -> u32 {
        self.inner.retries()
    }
}

#[allow(deprecated)]
fn short(m: &MavMessage) -> String {
    match m {
        MavMessage::MISSION_ITEM_INT(i) => format!("item {}", i.seq),
        MavMessage::MISSION_REQUEST(r) => format!("req {}", r.seq),
        MavMessage::MISSION_REQUEST_INT(r) => format!("req {}", r.seq),
        MavMessage::MISSION_ACK(a) => format!("ack {:?}", a.mavtype),
        MavMessage::MISSION_COUNT(c) => format!("count {}", c.count),
        other => format!("{other:?}"),
    }
}
