//! Relays checked by simulation, with code independent of the planner's: every sortie's
//! position is sampled every 10 s from its own path and timing, and at every sample each
//! working reconnaissance UAV must have a relay within range.

use sortie::plan::relay::{RelayError, RelayOptions, plan_relays, plan_relays_shifting};
use sortie::plan::{Observation, Sortie};
use sortie::scenario::*;
use sortie::units::*;
use std::collections::BTreeMap;

mod common;

fn scenario(relays_at_base: u32) -> Scenario {
    let mut fleet = BTreeMap::new();
    fleet.insert("FY-1".to_owned(), 4);
    if relays_at_base > 0 {
        fleet.insert("FY-2".to_owned(), relays_at_base);
    }
    Scenario {
        name: "relay-test".into(),
        description: String::new(),
        origin: Origin {
            position: LatLon::new(-35.363262, 149.165237),
            alt: Metres(584.0),
        },
        airframes: vec![AirframeType::paper_fy1(), AirframeType::paper_fy2()],
        sensors: vec![],
        required_sensors: vec![],
        bases: vec![Base {
            name: "B1".into(),
            position: Point2::new(0.0, 0.0),
            fleet,
        }],
        groups: vec![TargetGroup {
            name: "G".into(),
            radar: Radar {
                position: Point2::new(0.0, 300.0),
                radius: Km(70.0),
            },
            targets: vec![Target {
                name: "T".into(),
                position: Point2::new(0.0, 300.0),
            }],
        }],
        options: Options::default(),
        start: None,
    }
}

fn recon(id: &str, takeoff: f64, path: &[(f64, f64)]) -> Sortie {
    let path_km: Vec<Point2> = path.iter().map(|&(x, y)| Point2::new(x, y)).collect();
    let length: f64 = path_km.windows(2).map(|w| w[0].distance(w[1]).0).sum();
    Sortie {
        id: id.into(),
        airframe_type: "FY-1".into(),
        airframe_id: format!("{id}-airframe"),
        base: "B1".into(),
        role: Role::Recon,
        sensor: Some("S-2".into()),
        takeoff_h: Hours(takeoff),
        landing_h: Hours(takeoff + length / 200.0),
        path_km,
        path_latlon: vec![],
        times_h: None,
        observations: Vec::<Observation>::new(),
        length_km: Km(length),
        time_h: Hours(length / 200.0),
        exposure_h: Hours(0.0),
        covers: vec![],
        flown: None,
    }
}

/// Every relay property by simulation (tests/common); returns the number of relay airframes.
fn check(sc: &Scenario, recon: &[Sortie], relays: &[Sortie]) -> usize {
    let all: Vec<Sortie> = recon.iter().chain(relays).cloned().collect();
    let bad = common::relay_violations(sc, &all);
    assert!(bad.is_empty(), "{bad:#?}");
    common::airframes(&relays.iter().collect::<Vec<_>>())
}

/// Out to the radar area and back along x = `x`.
fn out_and_back(id: &str, takeoff: f64, x: f64) -> Sortie {
    recon(
        id,
        takeoff,
        &[(0.0, 0.0), (x, 300.0), (x, 360.0), (0.0, 0.0)],
    )
}

#[test]
fn one_uav_one_relay() {
    let sc = scenario(2);
    let r = vec![out_and_back("A", 1.0, 0.0)];
    let plan = plan_relays(&sc, &r, &RelayOptions::default()).unwrap();
    assert_eq!(check(&sc, &r, &plan.sorties), 1);
    assert_eq!(plan.lower_bound, 1);
    assert_eq!(plan.sorties[0].covers[0].sortie, "A");
}

#[test]
fn two_uavs_80_km_apart_share_a_relay() {
    let sc = scenario(2);
    let r = vec![out_and_back("A", 1.0, -40.0), out_and_back("B", 1.0, 40.0)];
    let plan = plan_relays(&sc, &r, &RelayOptions::default()).unwrap();
    assert_eq!(plan.lower_bound, 1);
    assert_eq!(check(&sc, &r, &plan.sorties), 1, "{:#?}", plan.notes);
    let covered: Vec<&str> = plan.sorties[0]
        .covers
        .iter()
        .map(|c| c.sortie.as_str())
        .collect();
    assert_eq!(covered, ["A", "B"]);
}

#[test]
fn two_uavs_160_km_apart_need_two() {
    let sc = scenario(2);
    let r = vec![out_and_back("A", 1.0, -80.0), out_and_back("B", 1.0, 80.0)];
    let plan = plan_relays(&sc, &r, &RelayOptions::default()).unwrap();
    assert_eq!(plan.lower_bound, 2, "{}", plan.bound_reason);
    assert!(plan.bound_reason.contains("A, B"), "{}", plan.bound_reason);
    assert_eq!(check(&sc, &r, &plan.sorties), 2);
}

#[test]
fn a_relay_hands_over_from_one_uav_to_the_next() {
    let sc = scenario(2);
    // A works 2.15–3.45 h; B reaches radar range at 3.55 h, 20 km from where A left it.
    let r = vec![out_and_back("A", 1.0, 0.0), out_and_back("B", 2.4, 20.0)];
    let plan = plan_relays(&sc, &r, &RelayOptions::default()).unwrap();
    assert_eq!(check(&sc, &r, &plan.sorties), 1);
    assert_eq!(
        plan.sorties.len(),
        1,
        "{:#?}",
        plan.sorties
            .iter()
            .map(|s| (&s.id, s.takeoff_h, s.landing_h, &s.covers))
            .collect::<Vec<_>>()
    );
    assert_eq!(plan.sorties[0].covers.len(), 2);
}

/// Works inside radar range for 6 h: a relay 1 h from base cannot stay (6 + 2 > 8 × 0.9 h).
fn long_work() -> Vec<Sortie> {
    let mut path = vec![(0.0, 0.0), (-50.0, 300.0)];
    for i in 0..12 {
        path.push(if i % 2 == 0 {
            (50.0, 300.0)
        } else {
            (-50.0, 300.0)
        });
    }
    path.push((0.0, 0.0));
    vec![recon("LONG", 0.5, &path)]
}

#[test]
fn a_tired_relay_is_relieved() {
    let sc = scenario(2);
    let r = long_work();
    let plan = plan_relays(&sc, &r, &RelayOptions::default()).unwrap();
    assert!(plan.sorties.len() >= 2, "{:#?}", plan.notes);
    assert_eq!(check(&sc, &r, &plan.sorties), 2);
    // Whatever the schedule, one relay cannot cover 6 h of work 1 h from base: the bound
    // says so, and the plan meets it.
    assert_eq!(plan.lower_bound, 2, "{}", plan.bound_reason);
    assert!(
        plan.bound_reason.contains("LONG needs a relay"),
        "{}",
        plan.bound_reason
    );
    assert_eq!(plan.airframes, 2);
}

#[test]
fn too_few_relays_is_refused_naming_the_uav_and_the_time() {
    let sc = scenario(1);
    let err = plan_relays(&sc, &long_work(), &RelayOptions::default()).unwrap_err();
    match err {
        RelayError::Uncoverable { sortie, at_h, why } => {
            assert_eq!(sortie, "LONG");
            assert!(at_h > 2.0 && at_h < 8.0, "{at_h}");
            assert!(why.contains("FY-2"), "{why}");
        }
        other => panic!("{other:?}"),
    }
    let mut no_relays = scenario(0);
    no_relays.airframes.retain(|a| a.role == Role::Recon);
    let err = plan_relays(&no_relays, &long_work(), &RelayOptions::default()).unwrap_err();
    assert_eq!(err, RelayError::NoRelayType(1));
}

#[test]
fn nothing_to_relay_outside_radar_range() {
    let sc = scenario(1);
    let r = vec![recon("SHORT", 0.0, &[(0.0, 0.0), (0.0, 100.0), (0.0, 0.0)])];
    let plan = plan_relays(&sc, &r, &RelayOptions::default()).unwrap();
    assert!(plan.sorties.is_empty());
    assert_eq!(plan.lower_bound, 0);
}

#[test]
fn delaying_a_takeoff_lets_one_relay_serve_both() {
    let sc = scenario(1);
    let mut r = vec![out_and_back("A", 1.0, -80.0), out_and_back("B", 1.0, 80.0)];
    assert!(
        plan_relays(&sc, &r, &RelayOptions::default()).is_err(),
        "one FY-2 cannot serve both at once"
    );
    let (plan, delays) = plan_relays_shifting(&sc, &mut r, &RelayOptions::default(), 4.0).unwrap();
    // The two work only briefly, on their way home, at the same time; any delay that
    // separates their windows lets one relay serve them in turn.
    assert_eq!(delays.len(), 1, "{delays:?}");
    assert!(delays[0].1 > 0.0, "{delays:?}");
    assert_eq!(check(&sc, &r, &plan.sorties), 1);
    assert!(
        plan.notes.iter().any(|n| n.contains("later than planned")),
        "{:#?}",
        plan.notes
    );
}

/// Out to the radar area at `x`, four hours of 30 km legs inside it, and home.
fn long_loops(id: &str, x: f64) -> Sortie {
    let mut path = vec![(0.0, 0.0)];
    for i in 0..27 {
        path.push((x, if i % 2 == 0 { 300.0 } else { 330.0 }));
    }
    path.push((0.0, 0.0));
    recon(id, 0.0, &path)
}

#[test]
fn a_relay_plan_needing_a_longer_delay_names_the_delay_that_works() {
    // Two UAVs 110 km apart work four hours each at the same time, and the only FY-2 can serve
    // one sortie at a time: the second must wait for the relay's flight home, its turnaround
    // and its flight back out, about seven hours, more than the default four.
    let sc = scenario(1);
    let uavs = vec![long_loops("A", -55.0), long_loops("B", 55.0)];
    let mut r = uavs.clone();
    let err = plan_relays_shifting(&sc, &mut r, &RelayOptions::default(), 4.0).unwrap_err();
    let RelayError::NeedsDelay {
        delay_h, delays, ..
    } = &err
    else {
        panic!("{err:?}");
    };
    let message = err.to_string();
    assert!(
        message.contains(&format!("--relay-delay-max {delay_h:.2}")),
        "{message}"
    );
    assert!(*delay_h > 4.0 && *delay_h < 12.0, "{delay_h}");
    assert!(
        delays.iter().all(|(_, d)| *d <= *delay_h + 1e-9),
        "{delays:?}"
    );
    // At the delay named, the plan is made, and it keeps both in range with the one FY-2.
    let mut r = uavs.clone();
    let (plan, applied) =
        plan_relays_shifting(&sc, &mut r, &RelayOptions::default(), *delay_h).unwrap();
    assert_eq!(check(&sc, &r, &plan.sorties), 1);
    assert!(applied.iter().any(|(_, d)| *d > 4.0), "{applied:?}");
    // Half an hour less is too little: the delay named is the least on the search's grid.
    let mut r = uavs.clone();
    assert!(plan_relays_shifting(&sc, &mut r, &RelayOptions::default(), delay_h - 0.5).is_err());
}

/// Eight hours of 60 km legs at `x`, 10–70 km from the base, all inside a radar range that
/// covers the whole area: longer than one relay may fly, so every UAV needs a relief.
fn eight_hours(id: &str, x: f64) -> Sortie {
    let mut path = vec![(0.0, 0.0)];
    for i in 0..26 {
        path.push((x, if i % 2 == 0 { 10.0 } else { 70.0 }));
    }
    path.push((0.0, 0.0));
    recon(id, 0.0, &path)
}

#[test]
fn reliefs_of_a_wave_fly_on_airframes_that_landed_early() {
    // Three UAVs 110 km apart each need their own relay (the bound: 3) for eight hours, which
    // no relay covers alone. Relieving all three when the first relays run dry takes three
    // fresh airframes (six in all); cutting one duty early lets its airframe turn round and
    // relieve the next, and so on: four airframes serve all three.
    let mut sc = scenario(8);
    sc.groups[0].radar = Radar {
        position: Point2::new(0.0, 60.0),
        radius: Km(1000.0),
    };
    let r = vec![
        eight_hours("A", -110.0),
        eight_hours("B", 0.0),
        eight_hours("C", 110.0),
    ];
    let plan = plan_relays(&sc, &r, &RelayOptions::default()).unwrap();
    assert_eq!(plan.lower_bound, 3, "{}", plan.bound_reason);
    let flown = check(&sc, &r, &plan.sorties);
    assert_eq!(flown as u32, plan.airframes);
    assert!(flown <= 4, "{flown} airframes: {:#?}", plan.notes);
    // Some airframe flies twice: a relief by one that landed early.
    assert!(plan.sorties.len() > flown, "{:#?}", plan.sorties.len());
}
