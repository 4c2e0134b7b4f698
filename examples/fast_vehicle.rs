//! A vehicle that is never the bottleneck: the in-memory ArduPilot-like vehicle of
//! `sortie::link::sim` served over UDP, for the upload benchmark (bench/upload_bench.py).
//!
//!     fast_vehicle SYSID URL [LOSS [SEED]]
//!
//! URL is the vehicle's side (`udpout:127.0.0.1:PORT` to send to a listening GCS). LOSS drops
//! that fraction of datagrams in each direction. It logs, flushed and stamped with the wall
//! clock, the lines the Python mock logs with --verbose (`count N ...`, `accepted N items ...`),
//! so the benchmark times both vehicles the same way.

use mavlink::dialects::common::*;
use mavlink::{AsyncMavConnection, MavHeader};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sortie::link::Peer;
use sortie::link::sim::{Vehicle, VehicleOptions};
use std::io::Write;
use std::time::Duration;
use tokio::time::{Instant, interval};

fn usage() -> ! {
    eprintln!("usage: fast_vehicle SYSID URL [LOSS [SEED]]");
    std::process::exit(2)
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        usage();
    }
    let Ok(sysid) = args[0].parse::<u8>() else {
        usage()
    };
    let loss: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    let conn = match mavlink::connect_async::<MavMessage>(&args[1]).await {
        Ok(c) => c,
        Err(e) => {
            eprintln!("fast_vehicle: {}: {e}", args[1]);
            std::process::exit(1)
        }
    };
    let me = Peer {
        system: sysid,
        component: 1,
    };
    let header = MavHeader {
        system_id: u32::from(sysid),
        component_id: 1,
        sequence: 0,
    };
    // As the Python mock: an item with the wrong seq gets INVALID_SEQUENCE and nothing else,
    // as ArduPilot answers it.
    let mut vehicle = Vehicle::new(
        me,
        VehicleOptions {
            quiet_invalid_sequence: true,
            ..VehicleOptions::default()
        },
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let origin = Instant::now();
    let mut tick = interval(Duration::from_millis(10));
    let mut out = Vec::new();
    let log = |line: String| {
        let mut e = std::io::stderr().lock();
        // Stamped as the Python mock stamps its lines, so the benchmark times both alike.
        let at = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        let _ = writeln!(e, "[fast {sysid} @{at:.6}] {line}");
        let _ = e.flush();
    };
    loop {
        tokio::select! {
            r = conn.recv() => {
                let Ok((h, msg)) = r else { continue };
                if rng.random_bool(loss) {
                    continue;
                }
                if let MavMessage::MISSION_COUNT(c) = &msg {
                    log(format!("count {} type 0 from {}/{}", c.count, h.system_id, h.component_id));
                }
                let Ok(system) = u8::try_from(h.system_id) else { continue };
                let from = Peer { system, component: h.component_id };
                vehicle.on_message_from(origin.elapsed(), from, &msg, &mut out);
                let n = vehicle.mission.len();
                for m in &out {
                    if let MavMessage::MISSION_ACK(a) = m
                        && a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED
                        && matches!(msg, MavMessage::MISSION_ITEM_INT(_))
                    {
                        log(format!("accepted {n} items type 0"));
                    }
                }
            }
            _ = tick.tick() => vehicle.on_tick(origin.elapsed(), &mut out),
        }
        for m in out.drain(..) {
            // Heartbeats always pass, as the benchmark's loss is the mission link's.
            if !rng.random_bool(loss) || matches!(m, MavMessage::HEARTBEAT(_)) {
                let _ = conn.send(&header, &m).await;
            }
        }
    }
}
