//! The spec download against the three vehicle sides of [`sim::Kind`], on simulated time,
//! lossless and over lossy, duplicating, reordering links, many seeds each.

use super::download::Download;
use crate::link::sim::{self, Kind, LinkModel, VEHICLE, Vehicle, VehicleOptions};
use crate::link::transfer::Timing;
use crate::link::{Autopilot, LinkError, verify};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavMessage};
use std::time::Duration;

const KINDS: [Kind; 3] = [Kind::ArduPilot, Kind::Px4, Kind::Mavsdk];
const LIMIT: Duration = Duration::from_secs(600);

fn vehicle(kind: Kind) -> Vehicle {
    Vehicle::new(VEHICLE, VehicleOptions::like(kind))
}

/// A read-back of `n` items from a fresh vehicle of `kind` over `link`, no round trip known
/// beforehand.
fn download(
    kind: Kind,
    n: usize,
    link: LinkModel,
    seed: u64,
) -> (sim::Run<Vec<MISSION_ITEM_INT_DATA>>, Vehicle) {
    download_timed(kind, n, link, seed, Timing::default())
}

/// [`download`] with the round trip the probe would have measured before it, as `upload
/// --verify` and `download` run it.
fn probed_download(
    kind: Kind,
    n: usize,
    link: LinkModel,
    seed: u64,
) -> (sim::Run<Vec<MISSION_ITEM_INT_DATA>>, Vehicle) {
    let timing = Timing {
        measured_rtt: Some(link.idle_round_trip()),
        ..Timing::default()
    };
    download_timed(kind, n, link, seed, timing)
}

fn download_timed(
    kind: Kind,
    n: usize,
    link: LinkModel,
    seed: u64,
    timing: Timing,
) -> (sim::Run<Vec<MISSION_ITEM_INT_DATA>>, Vehicle) {
    let mut v = [vehicle(kind)];
    v[0].mission = sim::mission(n);
    let down = Download::new(VEHICLE, kind.autopilot(), timing);
    let run = sim::run(down, &mut v, link, seed, LIMIT);
    let [v] = v;
    (run, v)
}

fn count(sent: &[MavMessage], pick: fn(&MavMessage) -> bool) -> usize {
    sent.iter().filter(|m| pick(m)).count()
}

#[test]
fn a_lossless_download_sends_every_request_once() {
    for kind in KINDS {
        let (run, _) = download(kind, 100, LinkModel::default(), 1);
        let got = run.result.as_ref().unwrap();
        verify::compare(&sim::mission(100), got, sim::EXACT).unwrap();
        let lists = count(&run.sent_by_gcs, |m| {
            matches!(m, MavMessage::MISSION_REQUEST_LIST(_))
        });
        assert_eq!((lists, run.requests_sent()), (1, 100), "{kind:?}");
    }
}

#[test]
fn every_vehicle_side_is_read_back_whole_through_a_lossy_link() {
    let mut passes = 0;
    for kind in KINDS {
        for seed in 0..12 {
            let (run, v) = download(kind, 200, LinkModel::lossy(0.2), seed);
            let got = run
                .result
                .as_ref()
                .unwrap_or_else(|e| panic!("{kind:?} seed {seed}: {e}"));
            verify::compare(&sim::mission(200), got, sim::EXACT)
                .unwrap_or_else(|e| panic!("{kind:?} seed {seed}: {e}"));
            passes += usize::from(v.downloads_aborted > 0);
        }
    }
    // Aborted passes happen (PX4 on a delayed duplicate request, MAVSDK after five sends) but
    // are the exception.
    assert!(
        passes < 12,
        "{passes} of 36 downloads were aborted by the vehicle"
    );
}

#[test]
fn a_download_mavsdk_gives_up_on_is_started_again() {
    // At 30 % loss each way five answers to one item are lost in a row often enough (0.24 % of
    // items) that MAVSDK's vehicle side gives up on some downloads; each is started again.
    let mut aborted = 0;
    for seed in 0..24 {
        let (run, v) = download(Kind::Mavsdk, 150, LinkModel::lossy(0.3), seed);
        let got = run.result.unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        verify::compare(&sim::mission(150), &got, sim::EXACT).unwrap();
        aborted += v.downloads_aborted;
    }
    assert!(
        aborted > 0,
        "no download was given up on: the test proves nothing"
    );
}

/// A scripted vehicle's header, and a download from it started at 0 and `step` later told
/// the vehicle holds three items: the download, the time, what it sent.
fn counted(
    autopilot: Autopilot,
    timing: Timing,
    step: Duration,
) -> (Download, mavlink::MavHeader, Duration, Vec<MavMessage>) {
    use crate::link::transfer::{GCS, Transfer};
    use mavlink::dialects::common::{MISSION_COUNT_DATA, MavMissionType};
    let header = mavlink::MavHeader {
        system_id: VEHICLE.system.into(),
        component_id: VEHICLE.component,
        sequence: 0,
    };
    let mut down = Download::new(VEHICLE, autopilot, timing);
    let mut out = Vec::new();
    down.start(Duration::ZERO, &mut out);
    let list = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: GCS.system,
        target_component: GCS.component,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    down.on_message(step, &header, &list, &mut out);
    (down, header, step, out)
}

/// Requests of item 1 a download sends to a vehicle that sent item 0 and then only heartbeats
/// (every 100 ms), before it starts a new pass.
fn requests_before_a_new_pass(autopilot: Autopilot) -> usize {
    use crate::link::transfer::Transfer;
    use mavlink::MavHeader;
    use mavlink::dialects::common::{HEARTBEAT_DATA, MavType};
    let step = Duration::from_millis(10);
    let (mut down, header, mut now, mut out) = counted(autopilot, Timing::default(), step);
    now += step;
    out.clear();
    down.on_message(now, &header, &item(0), &mut out);
    let mut heartbeat_at = now;
    let mut seq = 1;
    while now < Duration::from_secs(30) {
        if heartbeat_at <= down.deadline() {
            now = heartbeat_at;
            heartbeat_at += Duration::from_millis(100);
            let beat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                mavtype: MavType::MAV_TYPE_FIXED_WING,
                ..Default::default()
            });
            seq += 1;
            let header = MavHeader {
                sequence: seq,
                ..header
            };
            down.on_message(now, &header, &beat, &mut out);
        } else {
            now = down.deadline();
            down.on_tick(now, &mut out);
        }
        if out
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_REQUEST_LIST(_)))
        {
            break;
        }
    }
    count(
        &out,
        |m| matches!(m, MavMessage::MISSION_REQUEST_INT(r) if r.seq == 1),
    )
}

#[test]
fn a_download_goes_again_sooner_on_a_vehicle_that_stops_serving_an_item() {
    // MAVSDK sends an item four times and is silent after: the new pass starts after ten
    // unanswered requests of it (false alarms 0.4 % of 200-item read-backs at 20 % loss each
    // way, see download.rs), not the twelve that are waited for on PX4 and ArduPilot, whose
    // vehicle sides answer every request.
    let mavsdk = requests_before_a_new_pass(Kind::Mavsdk.autopilot());
    assert_eq!(mavsdk, 10, "MAVSDK");
    assert_eq!(requests_before_a_new_pass(Autopilot::Px4), 12, "PX4");
}

#[test]
fn a_px4_download_aborted_by_a_stale_request_is_started_again() {
    let link = LinkModel {
        duplicate: 0.3,
        jitter: Duration::from_millis(2),
        ..Default::default()
    };
    let mut aborted = 0;
    for seed in 0..6 {
        let (run, v) = download(Kind::Px4, 60, link, seed);
        let got = run.result.unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        verify::compare(&sim::mission(60), &got, sim::EXACT).unwrap();
        aborted += v.downloads_aborted;
    }
    assert!(
        aborted > 0,
        "no download was aborted: the test proves nothing"
    );
}

#[test]
fn a_pipelined_transfer_to_a_vehicle_that_does_not_take_it_hands_over_within_a_second() {
    use crate::link::pipelined;
    // PX4 aborts a download on the first request out of order; its answer is an ERROR, and
    // the pipelined download says so at once rather than after the give-up bound.
    let mut handed_over = 0;
    for seed in 0..10 {
        let mut v = [vehicle(Kind::Px4)];
        v[0].mission = sim::mission(200);
        let down = pipelined::download::Download::new(VEHICLE, Autopilot::Px4, Timing::default());
        let run = sim::run(down, &mut v, LinkModel::lossy(0.2), seed, LIMIT);
        match run.result {
            Ok(got) => verify::compare(&sim::mission(200), &got, sim::EXACT)
                .map(|_| ())
                .unwrap(),
            Err(LinkError::NotPipelined(_)) => {
                handed_over += 1;
                assert!(
                    run.elapsed < Duration::from_secs(1),
                    "seed {seed}: {:?}",
                    run.elapsed
                );
            }
            Err(e) => panic!("seed {seed}: {e}"),
        }
    }
    assert!(handed_over > 0);
}

#[test]
fn a_stale_error_after_an_upload_does_not_fail_the_read_back() {
    // ArduPilot answers an item that arrives after the upload ended with MISSION_ACK ERROR. A
    // read-back starting just then sees those answers before the vehicle's count: one for each
    // copy of the upload's last items still on the way (six and more were seen with four
    // vehicles uploading at once on two cores).
    for pipelined in [false, true] {
        let mut v = [Vehicle::new(
            VEHICLE,
            VehicleOptions {
                stale_errors: 10,
                ..VehicleOptions::like(Kind::ArduPilot)
            },
        )];
        v[0].mission = sim::mission(30);
        let link = LinkModel::default();
        let got = if pipelined {
            let down = crate::link::pipelined::download::Download::new(
                VEHICLE,
                Autopilot::ArduPilot,
                Timing::default(),
            );
            sim::run(down, &mut v, link, 1, LIMIT).result
        } else {
            let down = Download::new(VEHICLE, Autopilot::ArduPilot, Timing::default());
            sim::run(down, &mut v, link, 1, LIMIT).result
        };
        let got = got.unwrap_or_else(|e| panic!("pipelined {pipelined}: {e}"));
        verify::compare(&sim::mission(30), &got, sim::EXACT).unwrap();
    }
}

#[test]
fn a_download_from_mavsdk_slowed_down_does_not_spend_its_sends_on_one_item() {
    // MAVSDK's vehicle side on a loaded machine: its answers stall where the timeout had learned
    // a fraction of a millisecond. Each request of an item it already sent is one of its four
    // sends; resends at the learned timeout spent them inside one stall, and the download
    // started pass after pass (a hundred, in three seconds, on a real MAVSDK).
    let link = LinkModel {
        stall: Some((20, Duration::from_millis(8))),
        ..LinkModel::mock_like(0.0)
    };
    for seed in 0..4 {
        let (run, v) = probed_download(Kind::Mavsdk, 200, link, seed);
        let got = run.result.unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        verify::compare(&sim::mission(200), &got, sim::EXACT).unwrap();
        assert_eq!(v.downloads_aborted, 0, "seed {seed}: MAVSDK gave up");
    }
}

#[test]
fn a_resend_before_any_round_trip_is_not_taken_for_a_spurious_one() {
    // No probe, so no round trip known: the list request or the first item going twice is
    // no sign of a timeout too short. Taken for one, it raised the timeout's floor from the
    // initial 250 ms and every later loss waited that long: 28-32 s of simulated time for
    // three seeds in eight, where the others took 0.07-0.3 s.
    for kind in KINDS {
        for seed in 0..8 {
            let (run, _) = download(kind, 200, LinkModel::mock_like(0.2), seed);
            let got = run
                .result
                .as_ref()
                .unwrap_or_else(|e| panic!("{kind:?} seed {seed}: {e}"));
            verify::compare(&sim::mission(200), got, sim::EXACT).unwrap();
            assert!(
                run.elapsed < Duration::from_secs(5),
                "{kind:?} seed {seed}: {:?} of simulated time",
                run.elapsed
            );
        }
    }
}

/// Item `seq` of [`counted`]'s three, addressed to us.
fn item(seq: usize) -> MavMessage {
    use crate::link::transfer::GCS;
    let mut item = sim::mission(3)[seq].clone();
    (item.target_system, item.target_component) = (GCS.system, GCS.component);
    MavMessage::MISSION_ITEM_INT(item)
}

/// The timeout of the first request for item 2 after item 1 came only after `resends`
/// unanswered resends, and that of the first request for item 0: a scripted vehicle with a
/// known round trip, which answers item 0 at once and, when `slow`, a second time a moment
/// later, as a vehicle does that answered a resend as well as the request before it.
fn timeout_after_resends(autopilot: Autopilot, resends: usize, slow: bool) -> (Duration, Duration) {
    use crate::link::transfer::Transfer;
    let step = Duration::from_millis(1);
    let timing = Timing {
        measured_rtt: Some(step),
        ..Timing::default()
    };
    let (mut down, header, mut now, mut out) = counted(autopilot, timing, step);
    let first = down.deadline() - now;
    now += step;
    down.on_message(now, &header, &item(0), &mut out);
    if slow {
        down.on_message(now + step / 4, &header, &item(0), &mut out);
    }
    for _ in 0..resends {
        now = down.deadline();
        down.on_tick(now, &mut out);
    }
    now += step;
    down.on_message(now, &header, &item(1), &mut out);
    (down.deadline() - now, first)
}

#[test]
fn after_a_run_of_losses_the_next_item_starts_from_the_estimate_unless_the_vehicle_is_slow() {
    // A vehicle that answers every request loses nothing by the next item starting from the
    // estimate again, while a doubled timeout kept through a run of losses makes each later
    // loss wait longer (traced through the lossy relay to PX4: one item's first request
    // waited 8 ms, and its resends 16 ... 131 ms; MAVSDK's 200-item read-backs at 20 % loss
    // took a median 2.4 s with the doubling kept, 1.4 s without).
    for kind in [Kind::Px4, Kind::Mavsdk] {
        let (next, first) = timeout_after_resends(kind.autopilot(), 4, false);
        assert_eq!(
            next, first,
            "{kind:?}: the next item waits {next:?}, not {first:?}"
        );
    }
    // MAVSDK that answered a resend as well as the request before it is slow, not lossy, and
    // each request spends one of its four sends of the item: the doubled timeout is kept
    // (Karn's rule) until a request answered alone gives a round trip.
    let (next, first) = timeout_after_resends(Kind::Mavsdk.autopilot(), 4, true);
    assert!(
        next >= first * 8,
        "slow MAVSDK: the next item waits {next:?} ({first:?} at first)"
    );
    // PX4 answers every request, so a slow one costs no sends.
    let (next, first) = timeout_after_resends(Kind::Px4.autopilot(), 4, true);
    assert_eq!(next, first, "slow PX4: the next item waits {next:?}");
}

/// Eight 200-item read-backs from PX4 through a link losing a fifth each way, the probe's
/// round trip known: their simulated time and request copies, none aborted by the vehicle.
fn px4_lossy_read_backs() -> (Duration, usize) {
    let (mut total, mut requests) = (Duration::ZERO, 0);
    for seed in 0..8 {
        let (run, v) = probed_download(Kind::Px4, 200, LinkModel::mock_like(0.2), seed);
        let got = run
            .result
            .as_ref()
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        verify::compare(&sim::mission(200), got, sim::EXACT).unwrap();
        assert_eq!(v.downloads_aborted, 0, "seed {seed}: PX4 aborted");
        total += run.elapsed;
        requests += run.requests_sent();
    }
    (total, requests)
}

#[test]
fn a_lossy_link_to_px4_gets_every_request_twice() {
    // PX4 answers a second request of the item it last sent ("again"), so on a link that loses
    // copies each request goes twice and a round trip fails only when both copies or both
    // answers are lost: the eight read-backs take 0.51 s of simulated time and 3 783 request
    // copies, where one copy a request took 0.72 s and 2 551 copies.
    let (total, requests) = px4_lossy_read_backs();
    assert!(
        requests > 8 * 200 * 2,
        "{requests} requests for 1 600 items"
    );
    assert!(
        total < Duration::from_millis(600),
        "{total:?} of simulated time"
    );
}

#[test]
fn a_spurious_resend_to_mavsdk_costs_one_request_not_one_an_item() {
    // A lossless link to a vehicle that pauses 5 ms every 150 messages: a timeout fires during
    // a pause and the item goes twice. Its second answer, arriving while the next item is
    // wanted, is no sign the vehicle went back; asking again for the next item spent one of
    // its four sends and drew a second answer of that one too, and so on to the end.
    for seed in 0..4 {
        let (run, _) = probed_download(Kind::Mavsdk, 200, LinkModel::mock_like(0.0), seed);
        let got = run
            .result
            .as_ref()
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        verify::compare(&sim::mission(200), got, sim::EXACT).unwrap();
        let requests = run.requests_sent();
        assert!(
            requests < 220,
            "seed {seed}: {requests} requests for 200 items"
        );
    }
}

#[test]
fn a_lost_count_from_mavsdk_ends_the_download_and_asks_again() {
    // MAVSDK serves one download at a time and answers a second list request with nothing,
    // sending its count again only on its own 0.5 s timer: after a lost count the download ends
    // what MAVSDK serves and then asks again. A count arriving in between answers the request
    // before and is not taken. PX4 answers every list request: it is asked again at once.
    use crate::link::transfer::{GCS, Transfer};
    use mavlink::dialects::common::{MISSION_COUNT_DATA, MavMissionResult, MavMissionType};
    let header = mavlink::MavHeader {
        system_id: VEHICLE.system.into(),
        component_id: VEHICLE.component,
        sequence: 0,
    };
    let answer = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: GCS.system,
        target_component: GCS.component,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    let lists =
        |out: &[MavMessage]| count(out, |m| matches!(m, MavMessage::MISSION_REQUEST_LIST(_)));
    let cancels = |out: &[MavMessage]| {
        count(out, |m| {
            matches!(m, MavMessage::MISSION_ACK(a)
                if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
        })
    };
    // A download of `kind` whose list request went unanswered: it, the timeout, what it sent.
    let timed_out = |kind: Kind| {
        let mut down = Download::new(VEHICLE, kind.autopilot(), Timing::default());
        let mut out = Vec::new();
        down.start(Duration::ZERO, &mut out);
        out.clear();
        let t = down.deadline();
        down.on_tick(t, &mut out);
        (down, t, out)
    };
    let (mut down, t, mut out) = timed_out(Kind::Mavsdk);
    assert_eq!(
        (cancels(&out), lists(&out)),
        (1, 0),
        "MAVSDK, first timeout: {out:?}"
    );
    out.clear();
    down.on_message(t + Duration::from_micros(10), &header, &answer, &mut out);
    assert!(
        out.is_empty(),
        "a count after the cancel was taken: {out:?}"
    );
    let t2 = down.deadline();
    assert!(
        t2 > t && t2 - t < Duration::from_millis(250),
        "asks again {:?} later",
        t2 - t
    );
    down.on_tick(t2, &mut out);
    assert_eq!(
        (cancels(&out), lists(&out)),
        (0, 1),
        "MAVSDK, second timeout: {out:?}"
    );
    out.clear();
    down.on_message(t2 + Duration::from_micros(10), &header, &answer, &mut out);
    assert_eq!(
        count(&out, |m| matches!(m, MavMessage::MISSION_REQUEST_INT(_))),
        1
    );

    let (_, _, out) = timed_out(Kind::Px4);
    assert_eq!((cancels(&out), lists(&out)), (0, 1), "PX4: {out:?}");
}
