//! Sensor geometry (the paper's Sections 3.4–3.5): from an ordered list of targets to the
//! polyline a sortie flies and the observations it makes on it.
//!
//! Readings we take:
//! - **S-2 (optical, range r)** photographs a target the moment the UAV is within r of it, so a
//!   route need only *touch* each target's disc, and a disc already crossed on the way counts
//!   (Section 3.5). The route starts as the targets in order; each visit point is then moved
//!   onto its disc where it minimises `dist(prev, p) + dist(p, next)` (no detour at all when
//!   the straight leg prev→next already crosses the disc), sweeping until the points settle;
//!   then visit points whose target the path already sees without them are dropped. Visit points are aimed
//!   [`OPTICAL_MARGIN`] inside the disc so that Dubins fillets of a few turn radii at the
//!   vertex (added later by `flight`) do not carry the track out of range.
//!   The observation is where the path *first* comes within r (`at_km`, `along_km`).
//! - **S-1 (side-looking, swath w, side right or left)** images a strip beside the track: a
//!   target is seen when it passes on that side within w. Each target gets its own straight
//!   imaging leg of [`imaging_leg_length`] with the target abeam its midpoint at lateral offset
//!   w/2 (the swath centre, for margin either way), in a direction that suits the flow (along
//!   previous leg end → next leg start, a few sweeps), then turned to the heading that
//!   shortens the way from the previous leg's end to the next leg's start (an offset leg's
//!   ends move as it turns). Legs are kept exact in the polyline: a
//!   leg is one segment of `path_km`, and its midpoint is the observation's `at_km`.

use crate::plan::model::Observation;
use crate::scenario::{Side, Target};
use crate::units::{Km, Metres, Point2};

/// How far inside an S-2 disc a visit point is aimed. A 70 m Dubins fillet at a bend of up
/// to 120° stays within 70 m of its vertex, so 100 m keeps the flown track within range.
pub const OPTICAL_MARGIN: Km = Km(0.1);

/// The S-1 imaging leg: at least 1 km, and at least 10 turn radii, so that the Dubins joins at
/// its ends (a turn radius or two long) never bend the part of the track that images.
pub fn imaging_leg_length(turn_radius: Metres) -> Km {
    Km(1.0_f64.max(10.0 * turn_radius.to_km().0))
}

const SWEEPS: usize = 4;

/// At most this many sweeps of the S-2 visit points; they usually settle in fewer.
const OPTICAL_SWEEPS: usize = 12;

/// A sortie's flown polyline (base to base) and what it observes.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorRoute {
    pub path: Vec<Point2>,
    pub observations: Vec<Observation>,
}

/// S-2 route from `base` through `targets` (in order) and back.
pub fn optical_route(base: Point2, targets: &[&Target], range: Km, sensor: &str) -> SensorRoute {
    let aim = Km((range.0 - OPTICAL_MARGIN.0).max(range.0 * 0.5));
    let n = targets.len();
    let mut pts: Vec<Point2> = targets.iter().map(|t| t.position).collect();
    // Sweeps until the points settle: each moves a point to its best place between its
    // neighbours, so the length never grows.
    for _ in 0..OPTICAL_SWEEPS {
        let mut moved = 0.0_f64;
        for i in 0..n {
            let prev = if i == 0 { base } else { pts[i - 1] };
            let next = if i + 1 == n { base } else { pts[i + 1] };
            let p = best_point_on_disc(prev, next, targets[i].position, aim);
            moved = moved.max(p.distance(pts[i]).0);
            pts[i] = p;
        }
        if moved < 1e-4 {
            break;
        }
    }
    // Drop visit points whose target the path sees anyway. Only the target itself and targets
    // dropped earlier can lose sight by a removal; the final check restores any that did.
    let mut kept = vec![true; n];
    for i in 0..n {
        let prev = (0..i).rev().find(|&j| kept[j]);
        let next = (i + 1..n).find(|&j| kept[j]);
        let a = prev.map_or(base, |j| pts[j]);
        let b = next.map_or(base, |j| pts[j]);
        let lo = prev.map_or(0, |j| j + 1);
        let hi = next.unwrap_or(n);
        let seen = |t: usize| segment_distance(a, b, targets[t].position) <= aim.0;
        if seen(i) && (lo..hi).filter(|&t| t != i && !kept[t]).all(seen) {
            kept[i] = false;
        }
    }
    loop {
        let path = assemble(base, &pts, &kept);
        // Where each target's neighbourhood is on the path: after the kept points before it.
        let mut hint = vec![0usize; n];
        let mut k = 0;
        for t in 0..n {
            hint[t] = k;
            if kept[t] {
                k += 1;
            }
        }
        let missing: Vec<usize> = (0..n)
            .filter(|&t| !kept[t] && !path_within(&path, targets[t].position, aim, hint[t]))
            .collect();
        if missing.is_empty() {
            let observations = targets
                .iter()
                .map(|t| {
                    first_within(&path, t.position, range).map(|(at, along)| Observation {
                        target: t.name.clone(),
                        sensor: sensor.to_string(),
                        at_km: at,
                        along_km: along,
                    })
                })
                .collect::<Option<Vec<_>>>()
                .unwrap_or_default();
            return SensorRoute { path, observations };
        }
        for t in missing {
            kept[t] = true;
        }
    }
}

/// S-1 route from `base` through `targets` (in order) and back: one imaging leg per target.
pub fn side_looking_route(
    base: Point2,
    targets: &[&Target],
    side: Side,
    swath: Km,
    leg: Km,
    sensor: &str,
) -> SensorRoute {
    let n = targets.len();
    let offset = swath.0 / 2.0;
    // Initial directions: along previous target → next target.
    let mut dirs: Vec<Point2> = (0..n)
        .map(|i| {
            let prev = if i == 0 {
                base
            } else {
                targets[i - 1].position
            };
            let next = if i + 1 == n {
                base
            } else {
                targets[i + 1].position
            };
            unit_or(sub(next, prev), sub(targets[i].position, prev))
        })
        .collect();
    let leg_of = |i: usize, d: Point2| -> (Point2, Point2, Point2) {
        let side_vec = match side {
            Side::Right => Point2::new(d.y, -d.x),
            Side::Left => Point2::new(-d.y, d.x),
        };
        let t = targets[i].position;
        let mid = Point2::new(t.x - side_vec.x * offset, t.y - side_vec.y * offset);
        let h = leg.0 / 2.0;
        (
            Point2::new(mid.x - d.x * h, mid.y - d.y * h),
            mid,
            Point2::new(mid.x + d.x * h, mid.y + d.y * h),
        )
    };
    for _ in 0..SWEEPS {
        for i in 0..n {
            let prev_end = if i == 0 {
                base
            } else {
                leg_of(i - 1, dirs[i - 1]).2
            };
            let next_start = if i + 1 == n {
                base
            } else {
                leg_of(i + 1, dirs[i + 1]).0
            };
            dirs[i] = unit_or(sub(next_start, prev_end), dirs[i]);
        }
    }
    // The flow direction is a good heading, not the best: the leg is offset from the target,
    // so turning it moves its ends. Each heading is then refined where it shortens the way
    // from the previous leg's end to the next leg's start, a few sweeps.
    for _ in 0..SWEEPS {
        for i in 0..n {
            let prev_end = if i == 0 {
                base
            } else {
                leg_of(i - 1, dirs[i - 1]).2
            };
            let next_start = if i + 1 == n {
                base
            } else {
                leg_of(i + 1, dirs[i + 1]).0
            };
            let cost = |th: f64| {
                let (s, _, e) = leg_of(i, Point2::new(th.cos(), th.sin()));
                prev_end.distance(s).0 + e.distance(next_start).0
            };
            let th0 = dirs[i].y.atan2(dirs[i].x);
            let th = refine_angle(&cost, th0);
            if cost(th) < cost(th0) - 1e-12 {
                dirs[i] = Point2::new(th.cos(), th.sin());
            }
        }
    }
    let mut path = vec![base];
    let mut along = 0.0;
    let mut observations = Vec::with_capacity(n);
    for (i, t) in targets.iter().enumerate() {
        let (s, mid, e) = leg_of(i, dirs[i]);
        along += path[path.len() - 1].distance(s).0;
        // A leg that starts where the last one ended continues the polyline: no zero-length
        // segment for the autopilot to turn on.
        if path[path.len() - 1].distance(s).0 > 1e-9 {
            path.push(s);
        }
        observations.push(Observation {
            target: t.name.clone(),
            sensor: sensor.to_string(),
            at_km: mid,
            along_km: Km(along + leg.0 / 2.0),
        });
        along += leg.0;
        path.push(e);
    }
    path.push(base);
    SensorRoute { path, observations }
}

/// The angle near `th0` (radians) that minimises `cost`: the best of a coarse scan of the
/// circle, then a golden-section search around it. Deterministic.
fn refine_angle(cost: &dyn Fn(f64) -> f64, th0: f64) -> f64 {
    const SCAN: usize = 24;
    let step = std::f64::consts::TAU / SCAN as f64;
    let mut best = (cost(th0), th0);
    for k in 1..SCAN {
        let th = th0 + k as f64 * step;
        let c = cost(th);
        if c < best.0 {
            best = (c, th);
        }
    }
    let th = golden_min(&cost, best.1 - step, best.1 + step, 40);
    if cost(th) < best.0 { th } else { best.1 }
}

/// Golden-section search for the minimum of `f` on `lo..=hi` (taken as unimodal there):
/// the middle of the bracket after `rounds` narrowings.
fn golden_min(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, rounds: usize) -> f64 {
    let g = 0.5 * (5.0_f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..rounds {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    0.5 * (lo + hi)
}

/// Where a segment of `path` passes `target` abeam on `side` within `swath`: the abeam point
/// and the distance flown to it. Independent of how the route was built (tests use it).
pub fn side_looking_sight(
    path: &[Point2],
    target: Point2,
    side: Side,
    swath: Km,
) -> Option<(Point2, Km)> {
    let mut along = 0.0;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = sub(b, a);
        let len = (d.x * d.x + d.y * d.y).sqrt();
        if len > 0.0 {
            let v = sub(target, a);
            let t = (v.x * d.x + v.y * d.y) / (len * len);
            let cross = (d.x * v.y - d.y * v.x) / len; // > 0: target on the left
            let lateral = match side {
                Side::Right => -cross,
                Side::Left => cross,
            };
            if t > 0.0 && t < 1.0 && lateral > 0.0 && lateral <= swath.0 {
                return Some((a.lerp(b, t), Km(along + t * len)));
            }
        }
        along += len;
    }
    None
}

/// The first point of `path` within `range` of `target`, and the distance flown to it.
pub fn first_within(path: &[Point2], target: Point2, range: Km) -> Option<(Point2, Km)> {
    let mut along = 0.0;
    if let Some(&p) = path.first()
        && p.distance(target).0 <= range.0
    {
        return Some((p, Km(0.0)));
    }
    let r = range.0;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = a.distance(b).0;
        // Bounding-box rejection first: most segments are far from most targets.
        if target.x >= a.x.min(b.x) - r
            && target.x <= a.x.max(b.x) + r
            && target.y >= a.y.min(b.y) - r
            && target.y <= a.y.max(b.y) + r
            && let Some((t0, _)) = crate::plan::exposure::segment_in_disc(a, b, target, range)
        {
            return Some((a.lerp(b, t0), Km(along + t0 * len)));
        }
        along += len;
    }
    None
}

/// Does some segment of `path` pass within `range` of `target`? Searched outward from
/// segment `hint`, where the answer usually is.
fn path_within(path: &[Point2], target: Point2, range: Km, hint: usize) -> bool {
    let m = path.len().saturating_sub(1);
    let r = range.0;
    let near = |k: usize| {
        let (a, b) = (path[k], path[k + 1]);
        target.x >= a.x.min(b.x) - r
            && target.x <= a.x.max(b.x) + r
            && target.y >= a.y.min(b.y) - r
            && target.y <= a.y.max(b.y) + r
            && segment_distance(a, b, target) <= r
    };
    if m == 0 {
        return false;
    }
    let hint = hint.min(m - 1);
    for d in 0..m {
        let up = hint + d;
        let down = hint.checked_sub(d);
        if up >= m && down.is_none() {
            break;
        }
        if up < m && near(up) {
            return true;
        }
        if d > 0
            && let Some(k) = down
            && near(k)
        {
            return true;
        }
    }
    false
}

fn assemble(base: Point2, pts: &[Point2], kept: &[bool]) -> Vec<Point2> {
    let mut path = vec![base];
    for (p, &k) in pts.iter().zip(kept) {
        if k && path[path.len() - 1] != *p {
            path.push(*p);
        }
    }
    path.push(base);
    path
}

/// The point p of the disc (c, r) minimising |a p| + |p b|.
pub fn best_point_on_disc(a: Point2, b: Point2, c: Point2, r: Km) -> Point2 {
    let r = r.0;
    let q = closest_on_segment(a, b, c);
    if q.distance(c).0 <= r {
        return q;
    }
    let f = |th: f64| {
        let p = Point2::new(c.x + r * th.cos(), c.y + r * th.sin());
        a.distance(p).0 + p.distance(b).0
    };
    // The optimum lies on the arc between the directions to a and to b (the shorter way).
    let ta = (a.y - c.y).atan2(a.x - c.x);
    let tb = (b.y - c.y).atan2(b.x - c.x);
    let mut delta = tb - ta;
    while delta > std::f64::consts::PI {
        delta -= std::f64::consts::TAU;
    }
    while delta < -std::f64::consts::PI {
        delta += std::f64::consts::TAU;
    }
    let (lo, hi) = (ta.min(ta + delta), ta.max(ta + delta));
    let th = golden_min(&f, lo, hi, 80);
    Point2::new(c.x + r * th.cos(), c.y + r * th.sin())
}

/// The distance from `p` to segment a–b.
pub fn segment_distance(a: Point2, b: Point2, p: Point2) -> f64 {
    closest_on_segment(a, b, p).distance(p).0
}

fn closest_on_segment(a: Point2, b: Point2, p: Point2) -> Point2 {
    let d = sub(b, a);
    let l2 = d.x * d.x + d.y * d.y;
    if l2 == 0.0 {
        return a;
    }
    let v = sub(p, a);
    let t = ((v.x * d.x + v.y * d.y) / l2).clamp(0.0, 1.0);
    a.lerp(b, t)
}

fn sub(a: Point2, b: Point2) -> Point2 {
    Point2::new(a.x - b.x, a.y - b.y)
}

fn unit_or(v: Point2, fallback: Point2) -> Point2 {
    let l = (v.x * v.x + v.y * v.y).sqrt();
    if l > 1e-12 {
        return Point2::new(v.x / l, v.y / l);
    }
    let lf = (fallback.x * fallback.x + fallback.y * fallback.y).sqrt();
    if lf > 1e-12 {
        Point2::new(fallback.x / lf, fallback.y / lf)
    } else {
        Point2::new(1.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(name: &str, x: f64, y: f64) -> Target {
        Target {
            name: name.into(),
            position: Point2::new(x, y),
        }
    }

    #[test]
    fn disc_point_is_free_when_the_leg_crosses_the_disc() {
        let p = best_point_on_disc(
            Point2::new(-10.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(0.0, 5.0),
            Km(7.5),
        );
        assert!((p.y).abs() < 1e-12);
    }

    #[test]
    fn disc_point_beats_the_centre_by_the_triangle_inequality() {
        // Base at the origin, target 100 km north: out and back touches the disc at 92.5 km.
        let a = Point2::new(0.0, 0.0);
        let p = best_point_on_disc(a, a, Point2::new(0.0, 100.0), Km(7.5));
        assert!((p.distance(a).0 - 92.5).abs() < 1e-6);
        // Symmetric V: the optimum is at the apex side of the disc, on the symmetry axis.
        let p = best_point_on_disc(
            Point2::new(-50.0, 0.0),
            Point2::new(50.0, 0.0),
            Point2::new(0.0, 20.0),
            Km(7.5),
        );
        assert!(p.x.abs() < 1e-6 && (p.y - 12.5).abs() < 1e-6);
    }

    #[test]
    fn optical_route_sees_every_target_and_skips_crossed_discs() {
        let ts = [
            target("a", 0.0, 50.0),
            target("b", 3.0, 52.0), // inside a's neighbourhood: no extra vertex needed
            target("c", 20.0, 60.0),
        ];
        let refs: Vec<&Target> = ts.iter().collect();
        let base = Point2::new(0.0, 0.0);
        let r = optical_route(base, &refs, Km(7.5), "S-2");
        assert_eq!(r.observations.len(), 3);
        for t in &ts {
            let (_, _) = first_within(&r.path, t.position, Km(7.5)).expect("seen");
        }
        // Fewer than one vertex per target, and shorter than flying over the targets.
        assert!(r.path.len() < 2 + ts.len());
        let over: f64 = [base, ts[0].position, ts[1].position, ts[2].position, base]
            .windows(2)
            .map(|w| w[0].distance(w[1]).0)
            .sum();
        assert!(crate::plan::exposure::path_length(&r.path).0 < over - 10.0);
    }

    #[test]
    fn side_looking_legs_put_each_target_on_the_right_at_half_swath() {
        let ts = [
            target("a", 0.0, 50.0),
            target("b", 10.0, 55.0),
            target("c", 5.0, 40.0),
        ];
        let refs: Vec<&Target> = ts.iter().collect();
        let r = side_looking_route(
            Point2::new(0.0, 0.0),
            &refs,
            Side::Right,
            Km(2.0),
            Km(1.0),
            "S-1",
        );
        assert_eq!(r.path.len(), 2 + 2 * ts.len());
        for (i, t) in ts.iter().enumerate() {
            let (s, e) = (r.path[1 + 2 * i], r.path[2 + 2 * i]);
            assert!((s.distance(e).0 - 1.0).abs() < 1e-9);
            let (at, _) =
                side_looking_sight(&[s, e], t.position, Side::Right, Km(2.0)).expect("seen");
            assert!((at.distance(t.position).0 - 1.0).abs() < 1e-9);
            assert!(side_looking_sight(&[s, e], t.position, Side::Left, Km(2.0)).is_none());
            assert!(r.observations[i].at_km.distance(at).0 < 1e-9);
        }
    }
}
