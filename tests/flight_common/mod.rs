//! Hand-built scenarios and sorties for the flight tests (the planner is written elsewhere).
#![allow(dead_code)]

use sortie::plan::{Observation, PLAN_SCHEMA, Plan, Sortie, Totals};
use sortie::scenario::{
    AirframeType, Base, Options, Origin, Radar, Role, Scenario, Sensor, Target, TargetGroup,
};
use sortie::units::{Hours, Km, KmPerHour, LatLon, Metres, Point2};
use std::collections::BTreeMap;

pub fn scenario() -> Scenario {
    Scenario {
        name: "test".into(),
        description: String::new(),
        origin: Origin {
            position: LatLon::new(-35.363262, 149.165237),
            alt: Metres(584.0),
        },
        airframes: vec![AirframeType {
            name: "FY-1".into(),
            role: Role::Recon,
            speed: KmPerHour(200.0),
            endurance: Hours(10.0),
            altitude: Metres(300.0),
            turn_radius: Metres(70.0),
            max_bank: sortie::flight::bank::DEFAULT_MAX_BANK,
            relay_range: None,
        }],
        sensors: vec![Sensor::paper_s1(), Sensor::paper_s2()],
        required_sensors: vec!["S-1".into(), "S-2".into()],
        bases: vec![Base {
            name: "P01".into(),
            position: Point2::new(0.0, 0.0),
            fleet: BTreeMap::from([("FY-1".to_string(), 2)]),
        }],
        groups: vec![TargetGroup {
            name: "A01".into(),
            radar: Radar {
                position: Point2::new(3.0, 3.0),
                radius: Km(2.0),
            },
            targets: vec![
                Target {
                    name: "A0101".into(),
                    position: Point2::new(2.0, 1.0),
                },
                Target {
                    name: "A0102".into(),
                    position: Point2::new(1.6, 2.1),
                },
            ],
        }],
        options: Options::default(),
        start: None,
    }
}

fn length(path: &[Point2]) -> f64 {
    path.windows(2).map(|w| w[0].distance(w[1]).0).sum()
}

/// A sortie over `path` (base first and last) with observations given as (target, sensor,
/// segment index, parameter on the segment).
pub fn sortie(
    sc: &Scenario,
    id: &str,
    sensor: &str,
    path: Vec<Point2>,
    obs: &[(&str, usize, f64)],
) -> Sortie {
    let frame = sc.frame();
    let mut cum = vec![0.0];
    for w in path.windows(2) {
        cum.push(cum[cum.len() - 1] + w[0].distance(w[1]).0);
    }
    let observations = obs
        .iter()
        .map(|&(target, seg, t)| Observation {
            target: target.into(),
            sensor: sensor.into(),
            at_km: path[seg].lerp(path[seg + 1], t),
            along_km: Km(cum[seg] + t * path[seg].distance(path[seg + 1]).0),
        })
        .collect();
    let len = length(&path);
    Sortie {
        id: id.into(),
        airframe_type: "FY-1".into(),
        airframe_id: format!("{id}-af"),
        base: "P01".into(),
        role: Role::Recon,
        sensor: Some(sensor.into()),
        takeoff_h: Hours(0.0),
        landing_h: Hours(len / 200.0),
        path_latlon: path.iter().map(|&p| frame.to_latlon(p)).collect(),
        path_km: path,
        times_h: None,
        observations,
        length_km: Km(len),
        time_h: Hours(len / 200.0),
        exposure_h: Hours(0.0),
        covers: Vec::new(),
        flown: None,
    }
}

/// A tight 2 km layout: an S-2 sortie and an S-1 sortie with a straight imaging leg.
pub fn plan() -> Plan {
    let sc = scenario();
    let p = Point2::new;
    let s2 = sortie(
        &sc,
        "FY1-01",
        "S-2",
        vec![
            p(0.0, 0.0),
            p(1.5, 0.4),
            p(1.9, 1.8),
            p(0.6, 2.0),
            p(0.0, 0.0),
        ],
        &[("A0101", 1, 0.3), ("A0102", 2, 1.0)],
    );
    // Imaging leg: segment 1, heading north, targets on its right (east) within the swath.
    let s1 = sortie(
        &sc,
        "FY1-02",
        "S-1",
        vec![
            p(0.0, 0.0),
            p(1.0, -0.2),
            p(1.0, 2.4),
            p(-0.4, 1.2),
            p(0.0, 0.0),
        ],
        &[("A0101", 1, 0.46), ("A0102", 1, 0.9)],
    );
    let sorties = vec![s2, s1];
    let totals = Totals {
        distance_km: Km(sorties.iter().map(|s| s.length_km.0).sum()),
        ..Default::default()
    };
    Plan {
        schema: PLAN_SCHEMA.into(),
        seed: 1,
        scenario: sc,
        clusters: Vec::new(),
        sorties,
        totals,
        notes: Vec::new(),
        relays: None,
        start_utc: None,
    }
}
