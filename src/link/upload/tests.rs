//! The upload against the simulated vehicle sides of [`sim::Kind`], both paces, on simulated
//! time: what the vehicle ends up holding, and what it cost in copies sent.

use super::*;
use crate::link::sim::{self, Kind, LinkModel, VEHICLE, Vehicle, VehicleOptions};
use crate::link::verify;
use mavlink::dialects::common::{HEARTBEAT_DATA, MISSION_REQUEST_INT_DATA};

const LIMIT: Duration = Duration::from_secs(300);
const KINDS: [Kind; 3] = [Kind::ArduPilot, Kind::Px4, Kind::Mavsdk];

fn paces() -> [(&'static str, Pace); 2] {
    [("spec", Pace::spec()), ("pipelined", Pace::pipelined(8))]
}

fn run(
    n: usize,
    vopts: VehicleOptions,
    link: LinkModel,
    pace: Pace,
    seed: u64,
) -> (sim::Run<UploadReport>, Vehicle) {
    run_timed(n, vopts, link, pace, seed, Timing::default())
}

fn run_timed(
    n: usize,
    vopts: VehicleOptions,
    link: LinkModel,
    pace: Pace,
    seed: u64,
    timing: Timing,
) -> (sim::Run<UploadReport>, Vehicle) {
    let items = sim::mission(n);
    let autopilot = vopts.kind.autopilot();
    let mut v = [Vehicle::new(VEHICLE, vopts)];
    let up = Upload::new(VEHICLE, &items, timing, pace)
        .unwrap()
        .for_autopilot(autopilot);
    let run = sim::run(up, &mut v, link, seed, LIMIT);
    let [v] = v;
    (run, v)
}

fn holds(v: &Vehicle, n: usize) {
    verify::compare(&sim::mission(n), &v.mission, sim::EXACT).unwrap();
}

#[test]
fn lossless_uploads_send_every_message_once() {
    for kind in KINDS {
        for (name, pace) in paces() {
            let (run, v) = run(
                100,
                VehicleOptions::like(kind),
                LinkModel::default(),
                pace,
                1,
            );
            let report = run.result.as_ref().unwrap();
            assert_eq!((report.retries, report.restarts), (0, 0), "{kind:?} {name}");
            holds(&v, 100);
            let counts = run
                .sent_by_gcs
                .iter()
                .filter(|m| matches!(m, MavMessage::MISSION_COUNT(_)))
                .count();
            assert_eq!((counts, run.items_sent()), (1, 100), "{kind:?} {name}");
        }
    }
}

#[test]
fn every_vehicle_side_takes_a_mission_through_a_lossy_duplicating_reordering_link() {
    for kind in KINDS {
        for (name, pace) in paces() {
            for seed in 0..10 {
                let (run, v) = run(
                    200,
                    VehicleOptions::like(kind),
                    LinkModel::lossy(0.2),
                    pace,
                    seed,
                );
                if let Err(e) = &run.result {
                    panic!("{kind:?} {name} seed {seed}: {e}");
                }
                holds(&v, 200);
            }
        }
    }
}

#[test]
fn pipelining_pays_on_a_vehicle_far_away_and_a_loss_costs_it_little() {
    // 20 ms each way, as a telemetry radio: stop-and-wait pays a round trip per item.
    let far = LinkModel {
        latency: Duration::from_millis(20),
        ..Default::default()
    };
    let ardupilot = VehicleOptions::like(Kind::ArduPilot);
    let (spec, _) = run(200, ardupilot.clone(), far, Pace::spec(), 1);
    let (pipe, v) = run(200, ardupilot.clone(), far, Pace::pipelined(8), 1);
    holds(&v, 200);
    assert!(
        pipe.elapsed * 5 < spec.elapsed,
        "pipelined {:?}, spec {:?}",
        pipe.elapsed,
        spec.elapsed
    );
    // At 20 % loss it stays ahead of the spec's pace over the same link.
    let lossy_far = LinkModel { loss: 0.2, ..far };
    for seed in 0..3 {
        let (lossy, v) = run(200, ardupilot.clone(), lossy_far, Pace::pipelined(8), seed);
        lossy.result.as_ref().unwrap();
        holds(&v, 200);
        let (one, _) = run(200, ardupilot.clone(), lossy_far, Pace::spec(), seed);
        assert!(
            lossy.elapsed < one.elapsed,
            "seed {seed}: pipelined {:?}, spec {:?}",
            lossy.elapsed,
            one.elapsed
        );
    }
}

#[test]
fn a_vehicle_that_stalls_is_not_flooded_with_copies() {
    // A vehicle that takes 85 µs a message and stalls 20 ms every 40 messages (a Python mock
    // sharing two cores with three others): a machine that resent windows on its timeouts sent
    // over 50 copies of each item (examples/upload_sim's stalling row).
    let link = LinkModel {
        latency: Duration::from_micros(30),
        service: Duration::from_micros(85),
        stall: Some((40, Duration::from_millis(20))),
        ..Default::default()
    };
    for (name, pace) in paces() {
        for seed in 0..3 {
            let (run, v) = run(479, VehicleOptions::like(Kind::ArduPilot), link, pace, seed);
            run.result.as_ref().unwrap();
            holds(&v, 479);
            let per_item = run.items_sent() as f64 / 479.0;
            assert!(
                per_item < 1.5,
                "{name} seed {seed}: {per_item:.2} copies per item"
            );
            assert!(
                run.elapsed < Duration::from_secs(2),
                "{name}: {:?}",
                run.elapsed
            );
        }
    }
}

#[test]
fn a_link_that_loses_most_messages_is_not_flooded() {
    // 60 % each way: one round trip in six. The wanted item goes again with the timeout
    // doubling, never a window; at the spec's pace with at most a few items after it (a
    // timeout in a row reaches one further every second time, up to PROBE_REACH), which puts
    // the spec's pace here at 0.3-22 copies an item over seeds 0-11 (one probe: 7-19).
    let link = LinkModel {
        loss: 0.6,
        ..Default::default()
    };
    for (name, pace) in paces() {
        for seed in 0..3 {
            let (run, v) = run(100, VehicleOptions::like(Kind::ArduPilot), link, pace, seed);
            let per_item = run.items_sent() as f64 / 100.0;
            assert!(
                per_item < 25.0,
                "{name} seed {seed}: {per_item:.1} copies per item"
            );
            if run.result.is_ok() {
                holds(&v, 100);
            }
        }
    }
}

#[test]
fn a_lost_final_ack_is_recovered_on_every_vehicle_side() {
    for kind in KINDS {
        for (name, pace) in paces() {
            let link = LinkModel {
                drop_accepted: 1,
                ..Default::default()
            };
            let (run, v) = run(20, VehicleOptions::like(kind), link, pace, 3);
            if let Err(e) = &run.result {
                panic!("{kind:?} {name}: {e}");
            }
            holds(&v, 20);
        }
    }
}

#[test]
fn nack_no_space_and_silence_are_named() {
    let nack = VehicleOptions {
        nack: Some((5, MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)),
        ..VehicleOptions::like(Kind::ArduPilot)
    };
    let (r, _) = run(10, nack, LinkModel::default(), Pace::pipelined(8), 1);
    assert!(
        matches!(&r.result, Err(LinkError::Nack { what, result: MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME }) if what == "item 5 of 10"),
        "{:?}",
        r.result.map(|_| ())
    );
    let full = VehicleOptions {
        max_items: Some(5),
        ..VehicleOptions::like(Kind::ArduPilot)
    };
    let (r, _) = run(10, full, LinkModel::default(), Pace::spec(), 1);
    assert!(matches!(r.result, Err(LinkError::NoSpace { count: 10 })));
    let silent = VehicleOptions {
        silent_after: Some(3),
        ..VehicleOptions::like(Kind::Px4)
    };
    let (r, _) = run(10, silent, LinkModel::default(), Pace::spec(), 1);
    match r.result {
        Err(LinkError::Timeout { step, .. }) => assert!(
            step.contains("item 4 of 10 was never requested; nothing heard"),
            "{step}"
        ),
        other => panic!("{:?}", other.map(|_| ())),
    }
}

#[test]
fn busy_at_boot_is_retried() {
    let busy = VehicleOptions {
        busy_for: Duration::from_secs(1),
        ..VehicleOptions::like(Kind::ArduPilot)
    };
    let (r, v) = run(10, busy, LinkModel::default(), Pace::pipelined(8), 1);
    r.result.unwrap();
    holds(&v, 10);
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
        Vehicle::new(VEHICLE, VehicleOptions::like(Kind::ArduPilot)),
        Vehicle::new(other, VehicleOptions::like(Kind::ArduPilot)),
    ];
    let up = Upload::new(VEHICLE, &items, Timing::default(), Pace::pipelined(8)).unwrap();
    let run = sim::run(up, &mut v, LinkModel::default(), 1, LIMIT);
    assert_eq!(run.result.as_ref().unwrap().retries, 0);
    verify::compare(&items, &v[0].mission, sim::EXACT).unwrap();
    assert_eq!(run.items_sent(), 15);
}

fn header(mseq: u8) -> MavHeader {
    MavHeader {
        system_id: 7,
        component_id: 1,
        sequence: mseq,
    }
}

/// Feed `up` a request for `seq` at `ms` from a vehicle whose MAVLink sequence is `mseq`.
fn request(up: &mut Upload, ms: u64, mseq: u8, seq: u16, out: &mut Vec<MavMessage>) {
    let r = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    });
    up.on_message(Duration::from_millis(ms), &header(mseq), &r, out);
}

fn heartbeat(up: &mut Upload, ms: u64, mseq: u8, out: &mut Vec<MavMessage>) {
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
    up.on_message(Duration::from_millis(ms), &header(mseq), &hb, out);
}

fn vehicle_ack(up: &mut Upload, at: Duration, result: MavMissionResult, out: &mut Vec<MavMessage>) {
    let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 255,
        target_component: 190,
        mavtype: result,
        ..Default::default()
    });
    up.on_message(at, &header(0), &ack, out);
}

/// A 40-item upload whose first 20 items were asked for, one per millisecond, the vehicle's
/// MAVLink sequence numbers counting up from `first_mseq`.
fn twenty_items_in(first_mseq: u8, pace: Pace) -> (Upload, Vec<MavMessage>) {
    let mut up = Upload::new(VEHICLE, &sim::mission(40), Timing::default(), pace).unwrap();
    let mut out = Vec::new();
    up.start(Duration::ZERO, &mut out);
    for k in 0..20u16 {
        request(
            &mut up,
            1 + u64::from(k),
            first_mseq.wrapping_add(k as u8),
            k,
            &mut out,
        );
    }
    out.clear();
    (up, out)
}

#[test]
fn after_a_restart_requests_of_the_attempt_before_are_ignored() {
    for (_, pace) in paces() {
        let (mut up, mut out) = twenty_items_in(100, pace);
        // A reboot: 1.5 s of silence, then a heartbeat numbered from zero again.
        heartbeat(&mut up, 1520, 0, &mut out);
        assert!(
            matches!(out.as_slice(), [MavMessage::MISSION_COUNT(_)]),
            "{out:?}"
        );
        assert_eq!(up.reboots, vec![19]);
        out.clear();
        // Requests the vehicle sent before, delivered late: an item of the attempt before (19),
        // and one beyond anything sent in this one (35).
        request(&mut up, 1521, 1, 19, &mut out);
        request(&mut up, 1521, 2, 35, &mut out);
        assert_eq!(sim::items_in(&out), 0, "{out:?}");
        request(&mut up, 1522, 3, 0, &mut out);
        assert!(
            matches!(out.first(), Some(MavMessage::MISSION_ITEM_INT(i)) if i.seq == 0),
            "{out:?}"
        );
        // And once item 0 is asked for, a request beyond what this attempt sent is still stale.
        out.clear();
        request(&mut up, 1523, 4, 30, &mut out);
        assert!(out.is_empty(), "{out:?}");
    }
}

#[test]
fn a_link_that_only_dropped_out_is_no_reboot() {
    let (mut up, mut out) = twenty_items_in(250, Pace::spec());
    // Back further on in the sequence (wrapped round from 250).
    heartbeat(&mut up, 1520, 20, &mut out);
    assert!(out.is_empty(), "{out:?}");
    assert!(up.reboots.is_empty());
}

#[test]
fn a_vehicle_rebooting_again_and_again_fails_naming_it() {
    let timing = Timing::default();
    let mut up = Upload::new(VEHICLE, &sim::mission(10), timing, Pace::spec()).unwrap();
    let mut out = Vec::new();
    up.start(Duration::ZERO, &mut out);
    let mut t = 0;
    for _ in 0..=timing.retries {
        request(&mut up, t + 1, 50, 0, &mut out);
        heartbeat(&mut up, t + 1200, 0, &mut out);
        t += 1300;
    }
    match up.poll() {
        Status::Done(Err(LinkError::Timeout { step, .. })) => {
            assert!(step.contains("rebooted 6 times"), "{step}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_vehicle_that_rejects_every_item_is_given_up_on_within_the_bound() {
    let timing = Timing::default();
    let mut up = Upload::new(VEHICLE, &sim::mission(20), timing, Pace::pipelined(8)).unwrap();
    let mut out = Vec::new();
    up.start(Duration::ZERO, &mut out);
    request(&mut up, 1, 0, 0, &mut out);
    let bound = timing.give_up_after();
    let mut t = Duration::from_millis(2);
    let status = loop {
        match up.poll() {
            Status::Busy if t < bound * 2 => {}
            status => break status,
        }
        vehicle_ack(
            &mut up,
            t,
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            &mut out,
        );
        if t >= up.deadline() {
            up.on_tick(t, &mut out);
        }
        t += Duration::from_micros(200);
    };
    match status {
        Status::Done(Err(LinkError::Timeout { step, .. })) => {
            assert!(step.contains("item 1 of 20"), "{step}");
            assert!(step.contains("rejects every item"), "{step}");
            assert!(
                t <= bound + Duration::from_millis(100),
                "gave up after {t:?}"
            );
        }
        other => panic!("{other:?} after {t:?}"),
    }
}

#[test]
fn an_early_accepted_is_not_success_and_bad_missions_are_refused() {
    let items = sim::mission(3);
    let mut up = Upload::new(VEHICLE, &items, Timing::default(), Pace::spec()).unwrap();
    let mut out = Vec::new();
    up.start(Duration::ZERO, &mut out);
    vehicle_ack(
        &mut up,
        Duration::from_millis(1),
        MavMissionResult::MAV_MISSION_ACCEPTED,
        &mut out,
    );
    assert!(matches!(up.poll(), Status::Busy));
    let bad_seq = Upload::new(VEHICLE, &items[1..], Timing::default(), Pace::spec());
    assert!(matches!(bad_seq, Err(LinkError::InvalidMission(_))));
}

#[test]
fn a_vehicle_heard_that_never_answers_the_count_is_not_said_to_have_dropped_an_upload() {
    let mut up = Upload::new(VEHICLE, &sim::mission(10), Timing::default(), Pace::spec()).unwrap();
    let mut out = Vec::new();
    up.start(Duration::ZERO, &mut out);
    let mut result = None;
    for ms in (0..20_000u64).step_by(50) {
        if ms % 1000 == 500 {
            heartbeat(&mut up, ms, (ms / 1000) as u8, &mut out);
        }
        up.on_tick(Duration::from_millis(ms), &mut out);
        if let Status::Done(r) = up.poll() {
            result = Some(r);
            break;
        }
    }
    match result {
        Some(Err(LinkError::Timeout { step, .. })) => assert!(
            step.starts_with("MISSION_COUNT (10 items) was never answered; the vehicle is still heard but never answered the count"),
            "{step}"
        ),
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_ardupilot_whose_requests_are_lost_is_not_waited_on() {
    // ArduPilot rejects a copy of an item it holds, and asks again only after a second: when
    // its requests are lost, the machine learns where it is from its rejections. Simulated
    // time, the timers started from the link's round trip as `sortie upload` starts them. The
    // walk one item per round trip took up to 31 s here, the burst after a held item 1.1 s.
    let link = LinkModel::mock_like(0.2);
    let timing = Timing {
        measured_rtt: Some(link.idle_round_trip()),
        ..Timing::default()
    };
    let ardupilot = VehicleOptions::like(Kind::ArduPilot);
    let mut slowest = Duration::ZERO;
    for seed in 0..20 {
        let (run, v) = run_timed(
            200,
            ardupilot.clone(),
            link,
            Pace::pipelined(8),
            seed,
            timing,
        );
        run.result.as_ref().unwrap();
        holds(&v, 200);
        slowest = slowest.max(run.elapsed);
    }
    assert!(slowest < Duration::from_secs(3), "slowest {slowest:?}");
}

#[test]
fn only_a_vehicle_that_drops_items_ahead_in_silence_is_given_them_one_at_a_time() {
    // `auto` pipelines to ArduPilot and falls back when items sent ahead seem to vanish. At
    // 20 % loss each way six unanswered resends in a row happen about once in 500 items, so
    // over 1 000 items silence alone is no sign: a vehicle that has rejected an item with
    // INVALID_SEQUENCE keeps the pipelined pace. One that drops items ahead without a word (PX4
    // behind an ArduPilot heartbeat) still falls back, and still ends up holding the mission.
    let link = LinkModel::mock_like(0.2);
    let timing = Timing {
        measured_rtt: Some(link.idle_round_trip()),
        ..Timing::default()
    };
    let auto = Pace::of(Strategy::Pipelined, Strategy::Auto, &timing);
    assert!(auto.fall_back);
    let ardupilot = VehicleOptions::like(Kind::ArduPilot);
    let mut fell_back = Vec::new();
    for seed in 0..10 {
        let (run, v) = run_timed(1000, ardupilot.clone(), link, auto, seed, timing);
        if let Some(why) = &run.result.as_ref().unwrap().fell_back {
            fell_back.push((seed, why.clone()));
        }
        holds(&v, 1000);
    }
    assert!(fell_back.is_empty(), "ArduPilot fell back: {fell_back:?}");
    let silent = VehicleOptions::like(Kind::Px4);
    let mut fell = 0;
    for seed in 0..10 {
        let (run, v) = run_timed(200, silent.clone(), link, auto, seed, timing);
        fell += usize::from(run.result.as_ref().unwrap().fell_back.is_some());
        holds(&v, 200);
    }
    assert!(
        fell >= 5,
        "a silent vehicle fell back in {fell} of 10 uploads"
    );
}

#[test]
fn a_lost_final_ack_ends_unconfirmed_for_a_read_back_when_asked_not_restarted() {
    // Starting again costs the whole upload; `sortie upload` asks for the doubt to be handed
    // to a read-back instead. On every vehicle side and both paces the upload then ends after
    // one attempt, said unconfirmed unless the vehicle acknowledged a copy after all, with the
    // vehicle holding the mission.
    for kind in KINDS {
        for (name, pace) in paces() {
            let items = sim::mission(20);
            for drop_accepted in [0, 1] {
                let link = LinkModel {
                    drop_accepted,
                    ..Default::default()
                };
                let mut v = [Vehicle::new(VEHICLE, VehicleOptions::like(kind))];
                let up = Upload::new(VEHICLE, &items, Timing::default(), pace)
                    .unwrap()
                    .settled_by_readback();
                let run = sim::run(up, &mut v, link, 3, LIMIT);
                let report = match &run.result {
                    Ok(r) => r,
                    Err(e) => panic!("{kind:?} {name}: {e}"),
                };
                let counts = run
                    .sent_by_gcs
                    .iter()
                    .filter(|m| matches!(m, MavMessage::MISSION_COUNT(_)))
                    .count();
                assert_eq!(
                    (report.unconfirmed, report.restarts, counts),
                    // PX4 answers a repeat of the last item ACCEPTED again: that settles it.
                    (drop_accepted == 1 && kind != Kind::Px4, 0, 1),
                    "{kind:?} {name} drop_accepted {drop_accepted}"
                );
                holds(&v[0], 20);
            }
        }
    }
}

#[test]
fn on_a_link_losing_a_fifth_each_way_ardupilot_is_sent_twins_and_loses_fewer_windows() {
    // ArduPilot drops every item after one it lacks, so at 20 % loss one copy of each item
    // costs the window behind a lost one; twins make that 4 %. Simulated time, not wall time.
    // With one copy an item the median of these seeds was 0.62 s; twinned it is under 0.25 s.
    let link = LinkModel {
        loss: 0.2,
        ..Default::default()
    };
    let timing = Timing {
        measured_rtt: Some(link.idle_round_trip()),
        ..Timing::default()
    };
    let mut times = Vec::new();
    for seed in 0..9 {
        let items = sim::mission(1000);
        let mut v = [Vehicle::new(VEHICLE, VehicleOptions::like(Kind::ArduPilot))];
        let up = Upload::new(VEHICLE, &items, timing, Pace::pipelined(8))
            .unwrap()
            .settled_by_readback();
        let run = sim::run(up, &mut v, link, seed, LIMIT);
        let report = run.result.as_ref().unwrap();
        if !report.unconfirmed {
            holds(&v[0], 1000);
        }
        assert!(report.twins > 500, "seed {seed}: {} twins", report.twins);
        times.push(run.elapsed.as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    assert!(times[4] < 0.25, "median {:.3} s", times[4]);
}

#[test]
fn a_vehicle_that_pauses_on_a_clean_link_is_sent_no_twins() {
    // It answers late, not less: the share of copies answered is counted against those it has
    // worked through, not those sent a timeout ago.
    let link = LinkModel {
        stall: Some((40, Duration::from_millis(20))),
        ..LinkModel::mock_like(0.0)
    };
    let timing = Timing {
        measured_rtt: Some(link.idle_round_trip()),
        ..Timing::default()
    };
    let (run, v) = run_timed(
        500,
        VehicleOptions::like(Kind::ArduPilot),
        link,
        Pace::pipelined(8),
        1,
        timing,
    );
    let report = run.result.as_ref().unwrap();
    holds(&v, 500);
    assert_eq!(report.twins, 0);
}

/// The seqs of the items in `out`.
fn seqs_in(out: &[MavMessage]) -> Vec<u16> {
    out.iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_ITEM_INT(it) => Some(it.seq),
            _ => None,
        })
        .collect()
}

/// A spec-paced upload of `n` items to a vehicle of `autopilot`, started at 0.
fn spec_upload(autopilot: Autopilot, n: usize) -> (Upload, Vec<MavMessage>) {
    let mut up = Upload::new(VEHICLE, &sim::mission(n), Timing::default(), Pace::spec())
        .unwrap()
        .settled_by_readback()
        .for_autopilot(autopilot);
    let mut out = Vec::new();
    up.start(Duration::ZERO, &mut out);
    out.clear();
    (up, out)
}

#[test]
fn a_count_resent_to_mavsdk_goes_with_item_0() {
    // MAVSDK sends nothing for a second count while it receives the upload the first started,
    // and asks again only after 0.5 s: when its first request was lost, item 0 itself ends the
    // wait, and its request for item 1 carries the upload on. PX4 asks for item 0 again on a
    // second count, and answers an item outside an upload with ERROR: it gets the count alone.
    let (mut up, mut out) = spec_upload(Kind::Mavsdk.autopilot(), 5);
    let t = up.deadline();
    up.on_tick(t, &mut out);
    let counts = out
        .iter()
        .filter(|m| matches!(m, MavMessage::MISSION_COUNT(_)))
        .count();
    assert_eq!((counts, seqs_in(&out)), (1, vec![0]), "MAVSDK: {out:?}");
    out.clear();
    request(&mut up, t.as_millis() as u64 + 1, 1, 1, &mut out);
    assert_eq!(seqs_in(&out), vec![1], "MAVSDK asked for item 1");
    assert_eq!(up.progress().done, 1);

    let (mut up, mut out) = spec_upload(Kind::Px4.autopilot(), 5);
    let t = up.deadline();
    up.on_tick(t, &mut out);
    assert!(seqs_in(&out).is_empty(), "PX4: {out:?}");
}

#[test]
fn a_lost_final_ack_from_mavsdk_is_settled_without_waiting_for_a_heartbeat() {
    // MAVSDK sends its ACCEPTED once and answers nothing after: the copies of the last item
    // that follow a lost one draw silence, and the upload waited for the vehicle's next
    // heartbeat (up to a second) before it handed over to the read-back.
    for seed in 0..4 {
        let items = sim::mission(20);
        let mut v = [Vehicle::new(VEHICLE, VehicleOptions::like(Kind::Mavsdk))];
        let up = Upload::new(VEHICLE, &items, Timing::default(), Pace::spec())
            .unwrap()
            .settled_by_readback()
            .for_autopilot(Kind::Mavsdk.autopilot());
        let link = LinkModel {
            drop_accepted: 1,
            ..Default::default()
        };
        let run = sim::run(up, &mut v, link, seed, LIMIT);
        let report = run.result.as_ref().unwrap();
        assert!(report.unconfirmed, "seed {seed}: {report:?}");
        holds(&v[0], 20);
        assert!(
            run.elapsed < Duration::from_millis(200),
            "seed {seed}: settled after {:?} of simulated time",
            run.elapsed
        );
    }
}

/// Whether `seq` goes within `most` timeouts of an `n`-item upload whose vehicle asked for
/// the items up to `asked` and whose requests after were all lost.
fn sent_within(autopilot: Autopilot, n: usize, asked: u16, seq: u16, most: usize) -> bool {
    let (mut up, mut out) = spec_upload(autopilot, n);
    for k in 0..=asked {
        request(&mut up, 1 + u64::from(k), k as u8, k, &mut out);
    }
    (0..most).any(|_| {
        out.clear();
        let t = up.deadline();
        up.on_tick(t, &mut out);
        seqs_in(&out).contains(&seq)
    })
}

#[test]
fn timeouts_reach_as_far_as_a_vehicle_that_took_items_unasked() {
    // A vehicle that took the four items after the one it last asked for, every request since
    // lost, waits for the fifth; PX4 and MAVSDK drop in silence the copies of those they hold.
    // The timeouts reached three past the wanted item, and the vehicle's own re-request
    // (0.5 s on MAVSDK) ended the wait.
    for kind in [Kind::Px4, Kind::Mavsdk] {
        let sent = sent_within(kind.autopilot(), 40, 10, 15, 12);
        assert!(sent, "{kind:?}: item 15 never went");
    }
    // The last item, ahead of its request: PX4 answers a copy after it finished ACCEPTED
    // again and MAVSDK nothing, so it goes in the run; ArduPilot answers ERROR, so it does not.
    for kind in [Kind::Px4, Kind::Mavsdk] {
        let sent = sent_within(kind.autopilot(), 6, 2, 5, 6);
        assert!(sent, "{kind:?}: the last item never went");
    }
    let sent = sent_within(Kind::ArduPilot.autopilot(), 6, 2, 5, 6);
    assert!(!sent, "ArduPilot got the last item ahead of its request");
}
