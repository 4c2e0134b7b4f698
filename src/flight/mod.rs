//! Flight: turning a plan's sorties into the missions airframes actually fly. Pure.
//!
//! [`fly_sortie`] takes one sortie of a [`Plan`] and returns what its airframe flies:
//! - the points it must pass: every point of `path_km` and every observation point (an
//!   observation inside a segment becomes a point of its own, so that the camera trigger sits
//!   exactly there);
//! - headings at those points ([`headings`]) and the shortest Dubins path between consecutive
//!   poses at the airframe's turn radius ([`dubins`]);
//! - the polyline an autopilot is given: the plan's points, plus chords along every arc so
//!   that the polyline stays within `arc_tolerance` of the Dubins curve; straights get no
//!   extra points;
//! - the `MISSION_ITEM_INT` sequence ([`mission`]).
//!
//! Readings taken here:
//! - S-1 (side-looking) imaging legs stay straight: the segment of `path_km` holding an S-1
//!   observation is flown as a straight line with its own heading (both ends' headings are
//!   fixed to the segment direction). Where one vertex ends one imaging leg and starts another
//!   with a different heading, the second leg's fixed start moves to halfway between the vertex
//!   and its first observation, so both legs stay straight through their observation points.
//! - Take-off: the airframe climbs straight ahead along the heading the DP chooses at the base
//!   for `altitude / tan(climb_angle)`; the Dubins path starts at that climb-out point, at
//!   cruise altitude. The heading is free because a catapult or a runway choice sets it; the
//!   operator reads it off the first leg.
//! - Waits: a sortie with `times_h` (a relay keeping pace with the aircraft it covers) that
//!   reaches a point later than its cruise speed would bring it there loiters for the
//!   difference before that leg: a NAV_LOITER_TIME at the point, at the turn radius. A fixed
//!   wing cannot fly slower; orbiting keeps it on the plan's timetable, and the endurance check
//!   counts the loiter time.
//! - Points closer than a fifth of the tolerance to the previous one are dropped (the plan's
//!   points never are): coordinates are rounded to 1e−7° (≈ 1 cm), and a leg of centimetres
//!   would make the turn at its ends meaningless.

pub mod bank;
pub mod dubins;
pub mod endurance;
pub mod flown;
pub mod headings;
pub mod mission;
pub mod progress;
pub mod vehicle;

use crate::plan::{Plan, Sortie};
use crate::scenario::{AirframeType, Scenario, SensorKind};
use crate::units::{Km, KmPerHour, LatLon, Metres, Point2};
use headings::{Route, Waypoint};
use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use thiserror::Error;

/// How missions are shaped; the defaults are what `sortie plan` uses.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightOptions {
    /// Greatest distance between the polyline flown and the Dubins curve.
    pub arc_tolerance: Metres,
    /// Sampled headings per free point in the heading DP (16 or more).
    pub headings: usize,
    /// Climb and descent angle, degrees: sets the climb-out leg and the climb counted in
    /// endurance.
    pub climb_angle_deg: f64,
    /// NAV_TAKEOFF param1: ArduPlane's minimum pitch during take-off, degrees.
    pub takeoff_pitch_deg: f64,
}

impl Default for FlightOptions {
    fn default() -> Self {
        FlightOptions {
            arc_tolerance: Metres(5.0),
            headings: 32,
            climb_angle_deg: 8.0,
            takeoff_pitch_deg: 15.0,
        }
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum FlightError {
    #[error("sortie {sortie}: airframe type `{airframe}` is not in the scenario")]
    UnknownAirframe { sortie: String, airframe: String },
    #[error("sortie {sortie}: sensor `{sensor}` is not in the scenario")]
    UnknownSensor { sortie: String, sensor: String },
    #[error("sortie {sortie}: the path has {}; a sortie flies base to base", crate::words::of(*points, "point"))]
    ShortPath { sortie: String, points: usize },
    #[error(
        "sortie {sortie}: airframe type `{airframe}` has turn radius {radius} m; it must be positive"
    )]
    BadRadius {
        sortie: String,
        airframe: String,
        radius: f64,
    },
    #[error("sortie {sortie}: {what} is not a finite position")]
    BadPoint { sortie: String, what: String },
    #[error("sortie {sortie}: {items} mission items; MAVLink numbers at most 65535")]
    TooManyItems { sortie: String, items: usize },
    #[error(
        "sortie {sortie}: a wait of {} s at point {point} of the flown path; waits must lie within 0..={} s (the span of a plan's times, {} h)",
        crate::limits::show(*seconds),
        (crate::limits::PLAN_TIME_H.hi - crate::limits::PLAN_TIME_H.lo) * 3600.0,
        crate::limits::PLAN_TIME_H.hi - crate::limits::PLAN_TIME_H.lo
    )]
    BadWait {
        sortie: String,
        point: usize,
        seconds: f64,
    },
    #[error("option {option}: {message}")]
    BadOption {
        option: &'static str,
        message: String,
    },
}

/// What a point of the flown polyline is.
#[derive(Clone, Debug, PartialEq)]
pub enum PointKind {
    /// The base: take-off and the end of the path.
    Base,
    /// The end of the take-off climb, at cruise altitude.
    ClimbOut,
    /// A point of the plan's `path_km`.
    Planned,
    /// An observation point: the camera triggers here. Indices into `Sortie::observations`.
    Observation(Vec<usize>),
    /// A chord end inserted along an arc.
    Arc,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FlownPoint {
    /// In the scenario's plane (for maps drawn in it).
    pub local: Point2,
    pub latlon: LatLon,
    pub kind: PointKind,
    /// Seconds to loiter here before flying on (0: none).
    pub loiter_s: f64,
}

/// One sortie as flown.
#[derive(Clone, Debug)]
pub struct FlownSortie {
    pub sortie_id: String,
    pub airframe_type: String,
    pub airframe_id: String,
    /// The polyline the autopilot flies, base (take-off) first, base last.
    pub points: Vec<FlownPoint>,
    /// The chosen poses and Dubins legs (metres, in `plane`), for checks and drawings.
    pub route: Route,
    /// The plane the route was drawn in: tangent at the middle of the sortie's path, so that
    /// its turns are the ground's (see [`in_own_plane`]).
    pub plane: crate::geo::LocalFrame,
    /// Length of the take-off climb-out leg.
    pub climb_out: Metres,
    /// Climb-out plus the Dubins legs, in the local plane.
    pub dubins_length: Km,
    /// The plan's straight polyline `path_km`, in the local plane.
    pub straight_length: Km,
    /// The mission, seq 0 (home) first.
    pub items: Vec<MISSION_ITEM_INT_DATA>,
}

/// Every sortie of a plan, flown.
pub fn fly_plan(plan: &Plan, opts: &FlightOptions) -> Result<Vec<FlownSortie>, FlightError> {
    // Each sortie's mission depends on that sortie alone; rayon keeps their order.
    use rayon::prelude::*;
    plan.sorties
        .par_iter()
        .map(|s| fly_sortie(&plan.scenario, s, opts))
        .collect()
}

fn check_options(opts: &FlightOptions) -> Result<(), FlightError> {
    let tolerance = crate::limits::ARC_TOLERANCE_M;
    if !tolerance.contains(opts.arc_tolerance.0) {
        return Err(FlightError::BadOption {
            option: "--arc-tolerance",
            message: tolerance.refusal(opts.arc_tolerance.0, "it"),
        });
    }
    let (lo, hi) = crate::limits::HEADINGS;
    if !(lo..=hi).contains(&opts.headings) {
        return Err(FlightError::BadOption {
            option: "--headings",
            message: format!(
                "{}; it must be within {lo}..={hi} (16 or more recommended)",
                opts.headings
            ),
        });
    }
    if !(opts.climb_angle_deg > 0.0 && opts.climb_angle_deg < 90.0) {
        return Err(FlightError::BadOption {
            option: "climb angle",
            message: format!(
                "{}°; it must lie strictly between 0 and 90",
                opts.climb_angle_deg
            ),
        });
    }
    if !(-90.0..=90.0).contains(&opts.takeoff_pitch_deg) {
        return Err(FlightError::BadOption {
            option: "take-off pitch",
            message: format!("{}°; it must lie within -90..=90", opts.takeoff_pitch_deg),
        });
    }
    Ok(())
}

/// The airframe type of a sortie, checked for a usable turn radius.
pub fn airframe_of<'a>(
    scenario: &'a Scenario,
    sortie: &Sortie,
) -> Result<&'a AirframeType, FlightError> {
    let af =
        scenario
            .airframe(&sortie.airframe_type)
            .ok_or_else(|| FlightError::UnknownAirframe {
                sortie: sortie.id.clone(),
                airframe: sortie.airframe_type.clone(),
            })?;
    if !(af.turn_radius.0.is_finite() && af.turn_radius.0 > 0.0) {
        return Err(FlightError::BadRadius {
            sortie: sortie.id.clone(),
            airframe: af.name.clone(),
            radius: af.turn_radius.0,
        });
    }
    Ok(af)
}

/// A point the path must pass, before headings are chosen.
struct Node {
    at: Point2,
    fixed: Option<f64>,
    observations: Vec<usize>,
    /// Seconds to wait here, from the sortie's timetable.
    wait_s: f64,
}

/// Seconds to wait at each point of `path` before its next leg: the timetable's time for the
/// leg less the time to fly it at `speed`; waits under a second are noise.
fn waits(sortie: &Sortie, speed: KmPerHour) -> Vec<f64> {
    let path = &sortie.path_km;
    let mut out = vec![0.0; path.len()];
    let Some(times) = sortie.times_h.as_ref().filter(|t| t.len() == path.len()) else {
        return out;
    };
    for k in 0..path.len() - 1 {
        let fly = (path[k].distance(path[k + 1]) / speed).0;
        let wait = (times[k + 1].0 - times[k].0 - fly) * 3600.0;
        if wait >= 1.0 {
            out[k] = wait;
        }
    }
    out
}

/// Within this distance (km) an observation is taken to be at a path vertex: 0.5 m.
const SAME_POINT_KM: f64 = 0.0005;

fn heading_of(a: Point2, b: Point2) -> f64 {
    (b.y - a.y).atan2(b.x - a.x)
}

fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// Where on `path` (segment index, parameter) an observation lies: the nearest segment, ties
/// broken by the distance along the path, since a path may pass one point twice.
fn locate(path: &[Point2], cum: &[f64], at: Point2, along: f64) -> (usize, f64) {
    let mut best = (0usize, 0.0f64, f64::INFINITY, f64::INFINITY);
    for i in 0..path.len() - 1 {
        let (a, b) = (path[i], path[i + 1]);
        let len2 = (b.x - a.x).powi(2) + (b.y - a.y).powi(2);
        let t = if len2 > 0.0 {
            (((at.x - a.x) * (b.x - a.x) + (at.y - a.y) * (b.y - a.y)) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = at.distance(a.lerp(b, t)).0;
        let along_gap = (cum[i] + t * len2.sqrt() - along).abs();
        // Distances within a metre count as equal; then the one nearer in `along` wins.
        let better = d + 0.001 < best.2 || (d < best.2 + 0.001 && along_gap < best.3);
        if better {
            best = (i, t, d, along_gap);
        }
    }
    (best.0, best.1)
}

fn nodes_of(
    scenario: &Scenario,
    sortie: &Sortie,
    speed: KmPerHour,
) -> Result<Vec<Node>, FlightError> {
    let path = &sortie.path_km;
    let wait = waits(sortie, speed);
    let mut cum = vec![0.0];
    for w in path.windows(2) {
        cum.push(cum[cum.len() - 1] + w[0].distance(w[1]).0);
    }
    // Per segment: (parameter, observation index, side-looking?).
    let mut on_segment: Vec<Vec<(f64, usize, bool)>> = vec![Vec::new(); path.len() - 1];
    for (o, obs) in sortie.observations.iter().enumerate() {
        let sensor = scenario
            .sensor(&obs.sensor)
            .ok_or_else(|| FlightError::UnknownSensor {
                sortie: sortie.id.clone(),
                sensor: obs.sensor.clone(),
            })?;
        let side = matches!(sensor.kind, SensorKind::SideLooking { .. });
        let (seg, t) = locate(path, &cum, obs.at_km, obs.along_km.0);
        on_segment[seg].push((t, o, side));
    }
    let mut nodes = vec![Node {
        at: path[0],
        fixed: None,
        observations: Vec::new(),
        wait_s: 0.0,
    }];
    for (i, seg) in on_segment.iter_mut().enumerate() {
        seg.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (a, b) = (path[i], path[i + 1]);
        let Some(last) = nodes.last_mut() else {
            break;
        };
        last.wait_s += wait[i];
        if a.distance(b).0 < SAME_POINT_KM {
            last.observations.extend(seg.iter().map(|s| s.1));
            continue;
        }
        let d = heading_of(a, b);
        let straight = seg.iter().any(|s| s.2);
        if straight {
            match last.fixed {
                None => last.fixed = Some(d),
                Some(h) if angle_gap(h, d) > 1e-9 => {
                    let first = sortie.observations[seg[0].1].at_km;
                    let mid = last.at.lerp(first, 0.5);
                    if mid.distance(last.at).0 > SAME_POINT_KM {
                        nodes.push(Node {
                            at: mid,
                            fixed: Some(d),
                            observations: Vec::new(),
                            wait_s: 0.0,
                        });
                    }
                }
                Some(_) => {}
            }
        }
        let mut at_end = Vec::new();
        for &(_, o, _) in seg.iter() {
            let at = sortie.observations[o].at_km;
            let Some(last) = nodes.last_mut() else {
                break;
            };
            if at.distance(last.at).0 < SAME_POINT_KM {
                last.observations.push(o);
            } else if at.distance(b).0 < SAME_POINT_KM {
                at_end.push(o);
            } else {
                nodes.push(Node {
                    at,
                    fixed: straight.then_some(d),
                    observations: vec![o],
                    wait_s: 0.0,
                });
            }
        }
        nodes.push(Node {
            at: b,
            fixed: straight.then_some(d),
            observations: at_end,
            wait_s: 0.0,
        });
    }
    Ok(nodes)
}

/// Fly one sortie: headings, Dubins legs, the polyline and the mission items.
pub fn fly_sortie(
    scenario: &Scenario,
    sortie: &Sortie,
    opts: &FlightOptions,
) -> Result<FlownSortie, FlightError> {
    check_options(opts)?;
    let af = airframe_of(scenario, sortie)?;
    if sortie.path_km.len() < 2 {
        return Err(FlightError::ShortPath {
            sortie: sortie.id.clone(),
            points: sortie.path_km.len(),
        });
    }
    let finite = |p: Point2| p.x.is_finite() && p.y.is_finite();
    if let Some(i) = sortie.path_km.iter().position(|&p| !finite(p)) {
        return Err(FlightError::BadPoint {
            sortie: sortie.id.clone(),
            what: format!("path_km[{i}]"),
        });
    }
    if let Some(o) = sortie.observations.iter().find(|o| !finite(o.at_km)) {
        return Err(FlightError::BadPoint {
            sortie: sortie.id.clone(),
            what: format!("the observation of {}", o.target),
        });
    }
    let scenario_frame = scenario.frame();
    let (frame, own) = in_own_plane(scenario, sortie);
    let sortie = &own;
    let radius = af.turn_radius.0;
    let nodes = nodes_of(scenario, sortie, af.speed)?;
    let waypoints: Vec<Waypoint> = nodes
        .iter()
        .map(|n| Waypoint {
            x: n.at.x * 1000.0,
            y: n.at.y * 1000.0,
            fixed_heading: n.fixed,
        })
        .collect();
    let climb_out = af.altitude.0.max(0.0) / opts.climb_angle_deg.to_radians().tan();
    let route = headings::plan_route(&waypoints, radius, opts.headings, climb_out);

    let tol = opts.arc_tolerance.0;
    let min_leg = tol / 5.0;
    let sagitta = tol - min_leg;
    let mut pts: Vec<(Point2, PointKind, f64)> = vec![(nodes[0].at, PointKind::Base, 0.0)];
    let first = route.poses[0];
    let first_km = Point2::new(first.x / 1000.0, first.y / 1000.0);
    if climb_out / 1000.0 > min_leg / 1000.0 {
        pts.push((first_km, PointKind::ClimbOut, 0.0));
    }
    if !nodes[0].observations.is_empty() {
        // An observation at the base itself: trigger as soon as the climb is done.
        if let Some(last) = pts.last_mut() {
            last.1 = PointKind::Observation(nodes[0].observations.clone());
        }
    }
    // A wait at the base is flown as a loiter once at altitude.
    let mut carry_wait = nodes[0].wait_s;
    if pts.len() > 1
        && let Some(last) = pts.last_mut()
    {
        last.2 += carry_wait;
        carry_wait = 0.0;
    }
    let n_nodes = nodes.len();
    for (i, leg) in route.legs.iter().enumerate() {
        let node = &nodes[i + 1];
        let samples = leg.polyline(sagitta);
        let count = samples.len();
        for (j, s) in samples.into_iter().enumerate() {
            let is_node = j + 1 == count;
            let p = if is_node {
                node.at
            } else {
                Point2::new(s[0] / 1000.0, s[1] / 1000.0)
            };
            let wait = if is_node {
                node.wait_s + std::mem::take(&mut carry_wait)
            } else {
                0.0
            };
            let kind = if !is_node {
                PointKind::Arc
            } else if !node.observations.is_empty() {
                PointKind::Observation(node.observations.clone())
            } else if i + 2 == n_nodes {
                PointKind::Base
            } else {
                PointKind::Planned
            };
            let Some(prev) = pts.last() else { continue };
            let close = prev.0.distance(p).0 * 1000.0 < min_leg;
            if close && !is_node {
                continue;
            }
            if close && prev.1 == PointKind::Arc {
                pts.pop();
            } else if close {
                if let Some(prev) = pts.last_mut() {
                    prev.2 += wait;
                }
                // Two mandatory points within centimetres: keep one, with both roles.
                if let (Some(prev), PointKind::Observation(o)) = (pts.last_mut(), &kind) {
                    match &mut prev.1 {
                        PointKind::Observation(p) => p.extend(o.iter().copied()),
                        k => *k = kind.clone(),
                    }
                }
                continue;
            }
            pts.push((p, kind, wait));
        }
    }
    let points: Vec<FlownPoint> = pts
        .into_iter()
        .map(|(local, kind, loiter_s)| {
            let latlon = frame.to_latlon(local);
            FlownPoint {
                local: scenario_frame.to_local(latlon),
                latlon,
                kind,
                loiter_s,
            }
        })
        .collect();
    let straight_length = Km(cum_length(&sortie.path_km));
    let dubins_length = Metres(climb_out + route.length()).to_km();
    let mut flown = FlownSortie {
        sortie_id: sortie.id.clone(),
        airframe_type: sortie.airframe_type.clone(),
        airframe_id: sortie.airframe_id.clone(),
        points,
        route,
        plane: frame,
        climb_out: Metres(climb_out),
        dubins_length,
        straight_length,
        items: Vec::new(),
    };
    flown.items = mission::build(&flown, scenario, af, opts)?;
    Ok(flown)
}

/// The sortie in a plane tangent at the middle of its own path, and that plane. Turns and legs
/// are drawn in the plane and flown on the ground; the scenario's plane, tangent at its origin,
/// shrinks ground distances along the radius by the cosine of the angle from the origin, so at
/// 1 700 km out a 70 m turn drawn there is 67 m on the ground, past what the turn check allows.
/// Within a sortie's own reach of the middle of its path (under 900 km for an airframe of 1 800
/// km range) the shrink is under 1 %, and under 0.1 % within 300 km.
fn in_own_plane(scenario: &Scenario, sortie: &Sortie) -> (crate::geo::LocalFrame, Sortie) {
    let plane = scenario.frame();
    let (lo, hi) = sortie.path_km.iter().fold(
        (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            (
                Point2::new(lo.x.min(p.x), lo.y.min(p.y)),
                Point2::new(hi.x.max(p.x), hi.y.max(p.y)),
            )
        },
    );
    let middle = plane.to_latlon(Point2::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0));
    let own = crate::geo::LocalFrame::new(middle, scenario.origin.alt);
    let to_own = |p: Point2| own.to_local(plane.to_latlon(p));
    let mut s = sortie.clone();
    s.path_km = sortie.path_km.iter().map(|&p| to_own(p)).collect();
    for o in &mut s.observations {
        o.at_km = to_own(o.at_km);
    }
    (own, s)
}

fn cum_length(path: &[Point2]) -> f64 {
    path.windows(2).map(|w| w[0].distance(w[1]).0).sum()
}
