//! Mission items of flown sorties: structure, camera triggers at the observation points,
//! straight S-1 legs, turns within the radius, and endurance refusals with figures.

#[path = "flight_common/mod.rs"]
mod common;

use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame};
use sortie::flight::endurance::{CheckOptions, allowed_turn, check_mission, check_plan};
use sortie::flight::{FlightOptions, PointKind, fly_plan, fly_sortie};
use sortie::units::{Hours, Point2};

fn opts() -> FlightOptions {
    FlightOptions::default()
}

/// The checks at a 10 % reserve and `o`'s climb angle.
fn checks(o: &FlightOptions) -> CheckOptions {
    CheckOptions {
        reserve_fraction: 0.1,
        strict: false,
        climb_angle_deg: o.climb_angle_deg,
    }
}

#[test]
fn items_follow_the_ardupilot_convention() {
    let plan = common::plan();
    let frame = plan.scenario.frame();
    for f in fly_plan(&plan, &opts()).unwrap() {
        let it = &f.items;
        let base = frame.to_latlon(Point2::new(0.0, 0.0));
        assert_eq!(it[0].command, MavCmd::MAV_CMD_NAV_WAYPOINT);
        assert_eq!(it[0].frame, MavFrame::MAV_FRAME_GLOBAL);
        assert_eq!(it[0].z, 584.0, "home altitude is AMSL");
        assert_eq!(it[0].x, (base.lat_deg * 1e7).round() as i32);
        assert_eq!(it[0].y, (base.lon_deg * 1e7).round() as i32);
        assert_eq!(it[1].command, MavCmd::MAV_CMD_NAV_TAKEOFF);
        assert_eq!((it[1].param1, it[1].z), (15.0, 300.0));
        assert_eq!(it[2].command, MavCmd::MAV_CMD_DO_CHANGE_SPEED);
        assert!((it[2].param2 - 200.0 / 3.6).abs() < 1e-4);
        assert_eq!(
            it.last().unwrap().command,
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH
        );
        for (i, x) in it.iter().enumerate() {
            assert_eq!(x.seq as usize, i);
            if x.command == MavCmd::MAV_CMD_NAV_WAYPOINT && i > 0 {
                assert_eq!(x.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT);
                assert_eq!(x.z, 300.0);
            }
        }
        // The waypoints are the flown polyline after the take-off point, rounded to 1e-7°.
        let wps: Vec<&MISSION_ITEM_INT_DATA> = it[3..]
            .iter()
            .filter(|x| x.command == MavCmd::MAV_CMD_NAV_WAYPOINT)
            .collect();
        assert_eq!(wps.len(), f.points.len() - 1);
        for (w, p) in wps.iter().zip(&f.points[1..]) {
            assert_eq!(w.x, (p.latlon.lat_deg * 1e7).round() as i32);
            assert_eq!(w.y, (p.latlon.lon_deg * 1e7).round() as i32);
        }
    }
}

#[test]
fn every_observation_point_is_flown_and_triggers_the_camera_there() {
    let plan = common::plan();
    let frame = plan.scenario.frame();
    for (s, f) in plan.sorties.iter().zip(fly_plan(&plan, &opts()).unwrap()) {
        for (o, obs) in s.observations.iter().enumerate() {
            let ll = frame.to_latlon(obs.at_km);
            let (x, y) = (
                (ll.lat_deg * 1e7).round() as i32,
                (ll.lon_deg * 1e7).round() as i32,
            );
            let at = f
                .items
                .iter()
                .position(|i| {
                    i.command == MavCmd::MAV_CMD_NAV_WAYPOINT
                        && (i.x - x).abs() <= 1
                        && (i.y - y).abs() <= 1
                })
                .unwrap_or_else(|| panic!("{}: no waypoint at observation {o}", s.id));
            let next = &f.items[at + 1];
            assert_eq!(
                next.command,
                MavCmd::MAV_CMD_DO_DIGICAM_CONTROL,
                "{}: obs {o}",
                s.id
            );
            assert_eq!(next.x, 1, "shoot");
            assert!(
                f.points
                    .iter()
                    .any(|p| matches!(&p.kind, PointKind::Observation(v) if v.contains(&o)))
            );
        }
        let triggers = f
            .items
            .iter()
            .filter(|i| i.command == MavCmd::MAV_CMD_DO_DIGICAM_CONTROL)
            .count();
        assert_eq!(
            triggers,
            s.observations.len(),
            "{}: one trigger per observation point",
            s.id
        );
    }
}

#[test]
fn side_looking_imaging_legs_are_flown_straight() {
    let plan = common::plan();
    let s = &plan.sorties[1];
    let f = fly_sortie(&plan.scenario, s, &opts()).unwrap();
    // In the plane the sortie was drawn in (tangent at its own middle).
    let own = |p: sortie::units::Point2| f.plane.to_local(plan.scenario.frame().to_latlon(p));
    let (a, b) = (own(s.path_km[1]), own(s.path_km[2]));
    let flown: Vec<_> = f
        .points
        .iter()
        .map(|p| f.plane.to_local(p.latlon))
        .collect();
    let at = |q: sortie::units::Point2| flown.iter().position(|p| p.distance(q).0 < 1e-6);
    let (ia, ib) = (at(a).unwrap(), at(b).unwrap());
    assert!(ib > ia);
    for (p, fp) in flown[ia..=ib].iter().zip(&f.points[ia..=ib]) {
        // Every flown point of the leg is on the segment, to a millimetre.
        let t = ((p.x - a.x) * (b.x - a.x) + (p.y - a.y) * (b.y - a.y)) / a.distance(b).0.powi(2);
        let off = p.distance(a.lerp(b, t.clamp(0.0, 1.0))).0 * 1e6;
        assert!(off < 1.0, "{p:?} is {off} mm off the imaging leg");
        assert!(fp.kind != PointKind::Arc, "no arc points on an imaging leg");
    }
    // The chosen heading at the leg's ends is the leg's own direction.
    let dir = (b.y - a.y).atan2(b.x - a.x);
    let near = |h: f64| {
        (h - dir)
            .rem_euclid(std::f64::consts::TAU)
            .min((dir - h).rem_euclid(std::f64::consts::TAU))
            < 1e-9
    };
    assert!(f.route.poses.iter().filter(|q| near(q.heading)).count() >= 2);
}

/// Turning angles at the items, computed in the local plane directly from the flown points.
#[test]
fn no_item_demands_a_turn_tighter_than_the_radius() {
    let plan = common::plan();
    for tol in [1.0, 5.0, 15.0] {
        let o = FlightOptions {
            arc_tolerance: sortie::units::Metres(tol),
            ..opts()
        };
        for f in fly_plan(&plan, &o).unwrap() {
            let p: Vec<[f64; 2]> = f
                .points
                .iter()
                .map(|p| [p.local.x * 1000.0, p.local.y * 1000.0])
                .collect();
            let mut worst: f64 = 0.0;
            for w in p.windows(3) {
                let (u, v) = (
                    [w[1][0] - w[0][0], w[1][1] - w[0][1]],
                    [w[2][0] - w[1][0], w[2][1] - w[1][1]],
                );
                let (l1, l2) = (u[0].hypot(u[1]), v[0].hypot(v[1]));
                let turn = (u[0] * v[1] - u[1] * v[0])
                    .atan2(u[0] * v[0] + u[1] * v[1])
                    .abs();
                // The bound: (mean of the two legs) / radius, with the chord allowance.
                let bound = (l1 + l2) / 2.0 / 70.0;
                worst = worst.max(turn / bound);
                assert!(
                    turn <= allowed_turn(l1, l2, 70.0),
                    "{} tol {tol}: {turn} rad with legs {l1}, {l2}",
                    f.sortie_id
                );
            }
            // Chords of an arc turn (φ/2)/sin(φ/2) times (chord / R); 3 % more where chords meet
            // straights or chords of another length.
            let phi = sortie::flight::dubins::max_chord_angle(tol * 0.8, 70.0);
            let allowance = (phi / 2.0) / (phi / 2.0).sin() * 1.03;
            assert!(
                worst < allowance,
                "{} tol {tol}: turn/(mean leg/R) reaches {worst} > {allowance}",
                f.sortie_id
            );
            println!(
                "{} tol {tol} m: worst turn / (mean leg / R) = {worst:.4} (allowed {allowance:.4})",
                f.sortie_id
            );
            // And the check on the items (WGS84) agrees: nothing too tight.
            let af = plan.scenario.airframe("FY-1").unwrap();
            let c = check_mission(
                &f.sortie_id,
                &f.airframe_id,
                &af.into(),
                &f.items,
                &checks(&o),
            );
            assert!(c.tight_turns.is_empty(), "{:?}", c.tight_turns);
        }
    }
}

#[test]
fn a_sharp_corner_is_reported_at_its_item() {
    let plan = common::plan();
    let f = fly_sortie(&plan.scenario, &plan.sorties[0], &opts()).unwrap();
    let mut items = f.items.clone();
    // Replace one arc waypoint by a point 40 m off to the side: a kink no 70 m turn can fly.
    let k = items
        .iter()
        .position(|i| i.seq > 5 && i.command == MavCmd::MAV_CMD_NAV_WAYPOINT)
        .unwrap();
    items[k].x += 4000; // 4000e-7° latitude ≈ 44 m north
    let af = plan.scenario.airframe("FY-1").unwrap();
    let c = check_mission(
        &f.sortie_id,
        &f.airframe_id,
        &af.into(),
        &items,
        &checks(&opts()),
    );
    assert!(!c.passes());
    assert!(
        c.tight_turns.iter().any(|t| t.seq == k as u16),
        "{:?}",
        c.tight_turns
    );
    assert!(c.tight_turns.iter().all(|t| t.implied_radius.0 < 70.0));
}

#[test]
fn a_mission_beyond_its_endurance_is_refused_with_the_figures() {
    let mut plan = common::plan();
    let flown = fly_plan(&plan, &opts()).unwrap();
    let missions: Vec<_> = flown
        .iter()
        .map(|f| (f.sortie_id.clone(), f.items.clone()))
        .collect();
    let ok = check_plan(&plan, &missions, &opts());
    assert!(ok.passes(), "{}", ok.table(true));
    let m = &ok.missions[0];
    // Required time from an independent sum: the polyline on the plane is within 0.1 % of the
    // WGS84 chords this close to the origin; climb and descent 2 × 300 m / sin 8°.
    let poly: f64 = flown[0]
        .points
        .windows(2)
        .map(|w| w[0].local.distance(w[1].local).0)
        .sum();
    let expect = (poly + 2.0 * 0.3 / 8f64.to_radians().sin()) / 200.0;
    assert!(
        (m.required.0 - expect).abs() / expect < 1e-3,
        "{} vs {expect}",
        m.required.0
    );

    // An airframe with 0.05 h endurance cannot fly a ~10 km sortie.
    plan.scenario.airframes[0].endurance = Hours(0.05);
    let bad = check_plan(&plan, &missions, &opts());
    assert!(!bad.passes());
    let m = &bad.missions[0];
    assert!((m.available.0 - 0.045).abs() < 1e-12, "10 % reserve");
    assert!(m.required > m.available);
    let table = bad.table(false);
    assert!(
        table.contains("FY1-01")
            && table.contains(&format!("{:.3}", m.required.0))
            && table.contains("0.045"),
        "{table}"
    );
}

#[test]
fn plans_that_fail_are_not_written() {
    let mut plan = common::plan();
    plan.scenario.airframes[0].endurance = Hours(0.05);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let err = sortie::formats::write_flight_files(&plan, &opts(), &out).unwrap_err();
    assert!(matches!(err, sortie::formats::FormatsError::Refused(_)));
    assert!(err.to_string().contains("needs"), "{err}");
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none());
}

/// 700 km from the origin the plane under-states distances; the mission is checked on WGS84
/// and must still pass its turn checks, and the WGS84 path must come out longer than the plane's.
#[test]
fn far_from_the_origin_turns_hold_and_length_is_measured_on_wgs84() {
    let mut plan = common::plan();
    let p = Point2::new;
    plan.scenario.bases[0].position = p(368.0, 319.0);
    let path = vec![
        p(368.0, 319.0),
        p(266.0, 720.0),
        p(267.0, 721.0),
        p(266.2, 722.5),
        p(265.0, 721.6),
        p(225.0, 605.0),
        p(368.0, 319.0),
    ];
    let s = common::sortie(
        &plan.scenario,
        "FAR",
        "S-2",
        path,
        &[("A0101", 1, 1.0), ("A0102", 3, 0.5)],
    );
    let f = fly_sortie(&plan.scenario, &s, &opts()).unwrap();
    let af = plan.scenario.airframe("FY-1").unwrap();
    let c = check_mission("FAR", "x", &af.into(), &f.items, &checks(&opts()));
    assert!(c.tight_turns.is_empty(), "{:?}", c.tight_turns);
    let plane: f64 = f
        .points
        .windows(2)
        .map(|w| w[0].local.distance(w[1].local).0)
        .sum();
    println!("far sortie: plane {plane:.3} km, WGS84 {:.3} km", c.path.0);
    assert!(
        c.path.0 > plane * 1.0005,
        "WGS84 {} vs plane {plane}",
        c.path.0
    );
    // The surface distance out there exceeds the plane's by about r²/6R² (0.2 % at 700 km).
    assert!(c.path.0 < plane * 1.01);
}

/// A timed sortie (a relay keeping pace) that reaches a point later than cruise would loiters
/// there for the difference, and the loiter time is counted against endurance.
#[test]
fn timetable_waits_become_loiters_counted_in_endurance() {
    let plan = common::plan();
    let p = Point2::new;
    let mut s = common::sortie(
        &plan.scenario,
        "R1",
        "S-2",
        vec![p(0.0, 0.0), p(20.0, 0.0), p(20.0, 20.0), p(0.0, 0.0)],
        &[],
    );
    s.sensor = None;
    // 20 km at 200 km/h is 0.1 h; the timetable gives 0.1 h to the first leg and 0.35 h to
    // the second: a 0.25 h (900 s) wait at (20, 0) before it.
    s.times_h = Some(vec![
        Hours(0.0),
        Hours(0.1),
        Hours(0.45),
        Hours(0.45 + 28.284271247 / 200.0),
    ]);
    let f = fly_sortie(&plan.scenario, &s, &opts()).unwrap();
    let loiters: Vec<_> = f
        .items
        .iter()
        .filter(|i| i.command == MavCmd::MAV_CMD_NAV_LOITER_TIME)
        .collect();
    assert_eq!(loiters.len(), 1);
    assert_eq!(loiters[0].param1, 900.0);
    assert_eq!(loiters[0].param3, 70.0);
    let frame = plan.scenario.frame();
    let at = frame.to_latlon(p(20.0, 0.0));
    assert_eq!(loiters[0].x, (at.lat_deg * 1e7).round() as i32);
    let af = plan.scenario.airframe("FY-1").unwrap();
    let with = check_mission("R1", "x", &af.into(), &f.items, &checks(&opts()));
    let without: Vec<_> = f
        .items
        .iter()
        .filter(|i| i.command != MavCmd::MAV_CMD_NAV_LOITER_TIME)
        .cloned()
        .collect();
    let plain = check_mission("R1", "x", &af.into(), &without, &checks(&opts()));
    assert!((with.required.0 - plain.required.0 - 0.25).abs() < 1e-9);
    assert!(with.passes(), "{:?}", with);
}

#[test]
fn a_mission_whose_home_is_not_its_base_is_flagged() {
    let mut plan = common::plan();
    let flown = fly_plan(&plan, &opts()).unwrap();
    let missions: Vec<_> = flown
        .iter()
        .map(|f| (f.sortie_id.clone(), f.items.clone()))
        .collect();
    plan.scenario.bases[0].position = Point2::new(3.0, 4.0);
    let r = check_plan(&plan, &missions, &opts());
    assert!(!r.passes());
    let m = &r.missions[0];
    assert!(
        m.problems
            .iter()
            .any(|p| p.contains("5000 m from base P01")),
        "{:?}",
        m.problems
    );
}

#[test]
fn a_non_finite_path_point_is_an_error_not_a_panic() {
    let plan = common::plan();
    let mut s = plan.sorties[0].clone();
    s.path_km[2].x = f64::NAN;
    let e = fly_sortie(&plan.scenario, &s, &opts()).unwrap_err();
    assert!(e.to_string().contains("path_km[2]"), "{e}");
}

/// Through the library, with no plan.json reader in between: a timetable that asks for a wait
/// of 1e308 s (or infinitely long) is an error, not a mission that takes all memory, and an
/// item that no vehicle flies fails the pre-takeoff check instead of being measured.
#[test]
fn waits_and_items_out_of_range_are_errors_through_the_library() {
    let plan = common::plan();
    for late in [1e308, f64::INFINITY, 1e9] {
        let mut s = plan.sorties[0].clone();
        let mut times: Vec<Hours> = (0..s.path_km.len()).map(|k| Hours(k as f64)).collect();
        times[1] = Hours(late);
        for t in times.iter_mut().skip(2) {
            *t = Hours(late);
        }
        s.times_h = Some(times);
        let e = fly_sortie(&plan.scenario, &s, &opts()).unwrap_err();
        assert!(
            e.to_string().contains("waits must lie within 0..="),
            "{late}: {e}"
        );
    }
    let f = fly_sortie(&plan.scenario, &plan.sorties[0], &opts()).unwrap();
    let limits = (&plan.scenario.airframes[0]).into();
    let mut items = f.items.clone();
    let speed = items
        .iter_mut()
        .find(|i| i.command == MavCmd::MAV_CMD_DO_CHANGE_SPEED)
        .unwrap();
    speed.param2 = f32::INFINITY;
    let m = check_mission("S", "-", &limits, &items, &CheckOptions::default());
    assert!(!m.passes());
    assert!(
        m.problems
            .iter()
            .any(|p| p.contains("DO_CHANGE_SPEED param2 (speed): inf m/s")),
        "{:?}",
        m.problems
    );
}

/// Relay sorties from the relay planner fly on their timetable: loiters make up for the speed
/// difference, so the mission's time (climb and descent aside) is the sortie's time.
#[test]
fn relay_sorties_fly_their_timetable() {
    use sortie::plan::relay::{RelayOptions, plan_relays};
    use sortie::scenario::AirframeType;
    use sortie::units::Km;
    let mut plan = common::plan();
    let sc = &mut plan.scenario;
    sc.airframes.push(AirframeType::paper_fy2());
    sc.bases[0].fleet.insert("FY-2".into(), 2);
    sc.groups[0].radar.position = Point2::new(0.0, 300.0);
    sc.groups[0].radar.radius = Km(70.0);
    let mut recon = common::sortie(
        sc,
        "A",
        "S-2",
        vec![
            Point2::new(0.0, 0.0),
            Point2::new(0.0, 300.0),
            Point2::new(30.0, 360.0),
            Point2::new(0.0, 0.0),
        ],
        &[],
    );
    recon.takeoff_h = Hours(1.0);
    recon.landing_h = Hours(1.0 + recon.length_km.0 / 200.0);
    let relays = plan_relays(sc, &[recon], &RelayOptions::default()).unwrap();
    assert!(!relays.sorties.is_empty());
    let af = sc.airframe("FY-2").unwrap().clone();
    for r in &relays.sorties {
        let f = fly_sortie(sc, r, &opts()).unwrap();
        let c = check_mission(
            &r.id,
            &r.airframe_id,
            &(&af).into(),
            &f.items,
            &checks(&opts()),
        );
        assert!(c.passes(), "{}", r.id);
        let flying = c.required.0 - c.climb.0 / 300.0;
        let planned = r.landing_h.0 - r.takeoff_h.0;
        println!(
            "{}: planned {planned:.3} h, mission {flying:.3} h ({:.3} h loitering)",
            r.id, c.loiter.0
        );
        assert!(
            c.loiter.0 > 0.0,
            "a 300 km/h relay keeping pace with a 200 km/h UAV must loiter"
        );
        assert!(
            (flying - planned).abs() / planned < 0.02,
            "{}: {flying} h vs {planned} h",
            r.id
        );
    }
}
