//! A saved plan's numbers, checked before anything is flown from them: plan.json is a file
//! anyone may edit, and everything after it (missions, files, uploads) computes from its
//! numbers without asking again.
//!
//! Its scenario is held to the scenario file's own limits ([`crate::scenario::limits`]), its
//! sorties to [`crate::limits`]: times within the plan's horizon and in order, positions in
//! the local plane, lengths and durations an airframe can fly.

use super::model::{Plan, Sortie};
use crate::flight::bank;
use crate::limits::{self, Range, show};
use crate::scenario::{Scenario, SensorKind, limits as scenario_limits};
use crate::units::{LatLon, Point2};
use thiserror::Error;

/// A number of a plan out of its range: `at` is its place in plan.json, e.g.
/// `sorties[1] "P06-FY-2-1-R1" times_h[0]`.
#[derive(Debug, Error, PartialEq)]
#[error("{at}: {message}")]
pub struct RangeError {
    pub at: String,
    pub message: String,
}

fn within(at: &dyn Fn() -> String, v: f64, range: Range, what: &str) -> Result<(), RangeError> {
    range
        .check(v, what)
        .map_err(|message| RangeError { at: at(), message })
}

fn time(at: &dyn Fn() -> String, v: f64) -> Result<(), RangeError> {
    if limits::PLAN_TIME_H.contains(v) {
        return Ok(());
    }
    Err(RangeError {
        at: at(),
        message: format!(
            "{} h; times must lie {} h of the plan's start (relays may take off before it)",
            show(v),
            limits::PLAN_TIME_H.describe().trim_end_matches(" h")
        ),
    })
}

fn point(at: &dyn Fn() -> String, p: Point2, plane_km: f64) -> Result<(), RangeError> {
    let r = p.x.hypot(p.y);
    if p.x.is_finite() && p.y.is_finite() && r <= plane_km {
        return Ok(());
    }
    Err(RangeError {
        at: at(),
        message: format!(
            "({}, {}) km, {} km from the origin; positions must lie within {} km of it (the local plane, an orthographic projection, ends at the Earth's radius)",
            show(p.x),
            show(p.y),
            show(r),
            show(plane_km)
        ),
    })
}

fn latlon(at: &dyn Fn() -> String, ll: LatLon) -> Result<(), RangeError> {
    within(
        &|| format!("{}.lat_deg", at()),
        ll.lat_deg,
        limits::LATITUDE_DEG,
        "latitudes",
    )?;
    within(
        &|| format!("{}.lon_deg", at()),
        ll.lon_deg,
        limits::LONGITUDE_DEG,
        "longitudes",
    )
}

/// A time not before `earlier`.
fn in_order(at: &dyn Fn() -> String, v: f64, earlier: f64, what: &str) -> Result<(), RangeError> {
    if v >= earlier {
        return Ok(());
    }
    Err(RangeError {
        at: at(),
        message: format!(
            "{} h is before {} h, {what}; a sortie's times never decrease",
            show(v),
            show(earlier)
        ),
    })
}

/// Check every number of `plan`; the first out of range, named by its place in plan.json.
pub fn check(plan: &Plan) -> Result<(), RangeError> {
    check_scenario(&plan.scenario)?;
    for (i, s) in plan.sorties.iter().enumerate() {
        check_sortie(i, s)?;
    }
    let n = plan.sorties.len().max(1) as f64;
    let km = Range::closed(0.0, limits::SORTIE_LENGTH_KM.hi * n, "km");
    let hours = Range::closed(0.0, limits::SORTIE_TIME_H.hi * n, "h");
    let t = &plan.totals;
    within(&|| "totals.distance_km".into(), t.distance_km.0, km, "it")?;
    if let Some(v) = t.flown_km {
        within(&|| "totals.flown_km".into(), v.0, km, "it")?;
    }
    if let Some(v) = t.flown_time_h {
        within(&|| "totals.flown_time_h".into(), v.0, hours, "it")?;
    }
    for (name, v) in [
        ("flight_time_h", t.flight_time_h.0),
        ("exposure_h", t.exposure_h.0),
        ("outside_h", t.outside_h.0),
    ] {
        within(&|| format!("totals.{name}"), v, hours, "it")?;
    }
    time(&|| "totals.makespan_h".into(), t.makespan_h.0)?;
    if let Some(r) = &plan.relays {
        within(&|| "relays.distance_km".into(), r.distance_km.0, km, "it")?;
        within(
            &|| "relays.flight_time_h".into(),
            r.flight_time_h.0,
            hours,
            "it",
        )?;
        for (j, d) in r.delays.iter().enumerate() {
            time(
                &|| format!("relays.delays[{j}] \"{}\" by_h", d.sortie),
                d.by_h.0,
            )?;
        }
    }
    Ok(())
}

fn check_sortie(i: usize, s: &Sortie) -> Result<(), RangeError> {
    let at = |field: &str| format!("sorties[{i}] \"{}\" {field}", s.id);
    time(&|| at("takeoff_h"), s.takeoff_h.0)?;
    time(&|| at("landing_h"), s.landing_h.0)?;
    in_order(
        &|| at("landing_h"),
        s.landing_h.0,
        s.takeoff_h.0,
        "the take-off",
    )?;
    for (k, &p) in s.path_km.iter().enumerate() {
        point(&|| at(&format!("path_km[{k}]")), p, limits::PLANE_KM)?;
    }
    if s.path_latlon.len() != s.path_km.len() {
        return Err(RangeError {
            at: at("path_latlon"),
            message: format!(
                "{} positions for the {} points of path_km",
                s.path_latlon.len(),
                s.path_km.len()
            ),
        });
    }
    for (k, &ll) in s.path_latlon.iter().enumerate() {
        latlon(&|| at(&format!("path_latlon[{k}]")), ll)?;
    }
    if let Some(times) = &s.times_h {
        if times.len() != s.path_km.len() {
            return Err(RangeError {
                at: at("times_h"),
                message: format!(
                    "{} times for the {} points of path_km; one time a point",
                    times.len(),
                    s.path_km.len()
                ),
            });
        }
        for (k, t) in times.iter().enumerate() {
            time(&|| at(&format!("times_h[{k}]")), t.0)?;
            if k > 0 {
                in_order(
                    &|| at(&format!("times_h[{k}]")),
                    t.0,
                    times[k - 1].0,
                    "the time of the point before",
                )?;
            }
        }
    }
    for (k, o) in s.observations.iter().enumerate() {
        let at_obs = |field: &str| at(&format!("observations[{k}] \"{}\" {field}", o.target));
        point(&|| at_obs("at_km"), o.at_km, limits::PLANE_KM)?;
        within(
            &|| at_obs("along_km"),
            o.along_km.0,
            limits::SORTIE_LENGTH_KM,
            "distances along a sortie",
        )?;
    }
    within(
        &|| at("length_km"),
        s.length_km.0,
        limits::SORTIE_LENGTH_KM,
        "a sortie's length",
    )?;
    within(
        &|| at("time_h"),
        s.time_h.0,
        limits::SORTIE_TIME_H,
        "a sortie's flight time",
    )?;
    within(
        &|| at("exposure_h"),
        s.exposure_h.0,
        limits::SORTIE_TIME_H,
        "a sortie's exposure",
    )?;
    if let Some(f) = &s.flown {
        within(
            &|| at("flown.length_km"),
            f.length_km.0,
            limits::SORTIE_LENGTH_KM,
            "a sortie's length",
        )?;
        within(
            &|| at("flown.time_h"),
            f.time_h.0,
            limits::SORTIE_TIME_H,
            "a sortie's flight time",
        )?;
        let hi = limits::SORTIE_TIME_H.hi;
        within(
            &|| at("flown.margin_h"),
            f.margin_h.0,
            limits::Range::closed(-hi, hi, "h"),
            "an endurance margin",
        )?;
    }
    for (k, c) in s.covers.iter().enumerate() {
        let at_cover = |field: &str| at(&format!("covers[{k}] \"{}\" {field}", c.sortie));
        time(&|| at_cover("from_h"), c.from_h.0)?;
        time(&|| at_cover("to_h"), c.to_h.0)?;
        in_order(&|| at_cover("to_h"), c.to_h.0, c.from_h.0, "its from_h")?;
    }
    Ok(())
}

/// The scenario a plan carries, held to the limits `sortie check` holds a scenario file to.
fn check_scenario(sc: &Scenario) -> Result<(), RangeError> {
    let o = &sc.origin;
    latlon(&|| "scenario.origin.position".into(), o.position)?;
    let (lo, hi) = scenario_limits::ORIGIN_ALT_M;
    within(
        &|| "scenario.origin.alt".into(),
        o.alt.0,
        Range::closed(lo, hi, "m"),
        "the ground's altitude above mean sea level",
    )?;
    for (i, a) in sc.airframes.iter().enumerate() {
        let at = |field: &str| format!("scenario.airframes[{i}] \"{}\" {field}", a.name);
        let (r_lo, r_hi) = scenario_limits::TURN_RADIUS_M;
        for (field, v, range) in [
            (
                "speed",
                a.speed.0,
                Range::above(0.0, scenario_limits::SPEED_KMH, "km/h"),
            ),
            (
                "endurance",
                a.endurance.0,
                Range::above(0.0, scenario_limits::ENDURANCE_H, "h"),
            ),
            (
                "altitude",
                a.altitude.0,
                Range::above(0.0, scenario_limits::ALTITUDE_M, "m"),
            ),
            (
                "turn_radius",
                a.turn_radius.0,
                Range::closed(r_lo, r_hi, "m"),
            ),
            (
                "max_bank",
                a.max_bank.0,
                Range::above(0.0, bank::MAX_BANK_LIMIT.0, "°"),
            ),
        ] {
            within(&|| at(field), v, range, "it")?;
        }
        if let Some(r) = a.relay_range {
            within(
                &|| at("relay_range"),
                r.0,
                Range::above(0.0, scenario_limits::RELAY_RANGE_KM, "km"),
                "it",
            )?;
        }
    }
    let sensor_km = Range::above(0.0, scenario_limits::SENSOR_KM, "km");
    for (i, s) in sc.sensors.iter().enumerate() {
        let (field, v) = match s.kind {
            SensorKind::SideLooking { swath, .. } => ("swath", swath.0),
            SensorKind::Optical { range } => ("range", range.0),
        };
        within(
            &|| format!("scenario.sensors[{i}] \"{}\" {field}", s.name),
            v,
            sensor_km,
            "it",
        )?;
    }
    let plane = scenario_limits::PLANE_KM;
    let mut fleet: u64 = 0;
    for (i, b) in sc.bases.iter().enumerate() {
        point(
            &|| format!("scenario.bases[{i}] \"{}\" position", b.name),
            b.position,
            plane,
        )?;
        fleet += b.fleet.values().map(|&n| u64::from(n)).sum::<u64>();
    }
    if fleet > scenario_limits::FLEET {
        return Err(RangeError {
            at: "scenario.bases".into(),
            message: format!(
                "own {fleet} airframes together; a scenario's bases own at most {}",
                scenario_limits::FLEET
            ),
        });
    }
    for (i, g) in sc.groups.iter().enumerate() {
        let at = |field: &str| format!("scenario.groups[{i}] \"{}\" {field}", g.name);
        point(&|| at("radar.position"), g.radar.position, plane)?;
        within(
            &|| at("radar.radius"),
            g.radar.radius.0,
            Range::above(0.0, scenario_limits::RADAR_RADIUS_KM, "km"),
            "it",
        )?;
        for (j, t) in g.targets.iter().enumerate() {
            point(
                &|| at(&format!("targets[{j}] \"{}\" position", t.name)),
                t.position,
                plane,
            )?;
        }
    }
    let opts = &sc.options;
    within(
        &|| "scenario.options.turnaround".into(),
        opts.turnaround.0,
        Range::closed(0.0, scenario_limits::TURNAROUND_H, "h"),
        "it",
    )?;
    let reserve = opts.reserve_fraction;
    if !(reserve.is_finite() && (0.0..1.0).contains(&reserve)) {
        return Err(RangeError {
            at: "scenario.options.reserve_fraction".into(),
            message: format!(
                "{}; it must be at least 0 and below 1 (0.1 = 10 %)",
                show(reserve)
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::{Hours, Km};

    fn plan() -> Plan {
        let sc = crate::scenario::generate::generate(
            &crate::scenario::generate::GenerateParams::for_targets(10, 1),
        )
        .expect("generates");
        let frame = sc.frame();
        let path = vec![
            Point2::new(0.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(0.0, 0.0),
        ];
        Plan {
            schema: super::super::PLAN_SCHEMA.into(),
            seed: 1,
            sorties: vec![Sortie {
                id: "S".into(),
                airframe_type: "FY-1".into(),
                airframe_id: "a".into(),
                base: "P01".into(),
                role: crate::scenario::Role::Recon,
                sensor: None,
                takeoff_h: Hours(0.0),
                landing_h: Hours(0.1),
                path_latlon: path.iter().map(|&p| frame.to_latlon(p)).collect(),
                times_h: Some(vec![Hours(0.0), Hours(0.05), Hours(0.1)]),
                path_km: path,
                observations: Vec::new(),
                length_km: Km(20.0),
                time_h: Hours(0.1),
                exposure_h: Hours(0.0),
                covers: Vec::new(),
                flown: None,
            }],
            scenario: sc,
            clusters: Vec::new(),
            totals: Default::default(),
            notes: Vec::new(),
            relays: None,
            start_utc: None,
        }
    }

    #[test]
    fn times_out_of_range_or_order_are_named() {
        let good = plan();
        assert_eq!(check(&good), Ok(()));
        for (t, words) in [
            (
                -1e308,
                "-1e308 h; times must lie within -1000..=10000 h of the plan's start",
            ),
            (f64::NAN, "NaN h; times must lie"),
            (9.2e18, "9.2e18 h"),
            (0.2, "0.05 h is before 0.2 h"),
        ] {
            let mut p = plan();
            let k = if t == 0.2 { 0 } else { 1 };
            p.sorties[0].times_h.as_mut().unwrap()[k] = Hours(t);
            let e = check(&p).unwrap_err().to_string();
            assert!(e.starts_with("sorties[0] \"S\" times_h["), "{e}");
            assert!(e.contains(words), "{words} in {e}");
        }
    }
}
