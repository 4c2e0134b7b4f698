//! Sensor geometry (the paper's Sections 3.4–3.5): from an ordered list of targets to the
//! polyline a sortie flies and the observations it makes on it.
//!
//! Readings we take:
//! - **S-2 (optical, range r)** photographs a target the moment the UAV is within r of it, so a
//!   route need only *touch* each target's disc, and a disc already crossed on the way counts
//!   (Section 3.5). The route starts as the targets in order; each visit point is then moved
//!   onto its disc where it minimises `dist(prev, p) + dist(p, next)` (no detour at all when
//!   the straight leg prev→next already crosses the disc), sweeping until the points settle;
//!   then visit points whose target the path already sees without them are dropped, and the
//!   rest settle again between their kept neighbours, a few rounds ([`touch`]: a point left on
//!   a straight run pins its neighbours, which one-at-a-time moves never free). Which order the
//!   sortie flies the discs in is [`crate::plan::reorder`]'s. Visit points are aimed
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

/// How far inside an S-2 disc of `range` the visit points are aimed.
pub fn optical_aim(range: Km) -> Km {
    Km((range.0 - OPTICAL_MARGIN.0).max(range.0 * 0.5))
}

/// S-2 route from `base` through `targets` (in order) and back.
pub fn optical_route(base: Point2, targets: &[&Target], range: Km, sensor: &str) -> SensorRoute {
    let centres: Vec<Point2> = targets.iter().map(|t| t.position).collect();
    let t = touch(base, &centres, optical_aim(range), centres.clone());
    optical_route_through(base, targets, range, sensor, &t)
}

/// Rounds of settling and dropping in [`touch`].
const TOUCH_ROUNDS: usize = 8;

/// The visit points of an S-2 tour (one per target, in order) and which of them the path
/// keeps as vertices: a dropped target's disc is crossed by the path anyway, and its point lies
/// on the path where the path passes closest, when that is near enough.
#[derive(Clone, Debug)]
pub struct Touch {
    pub pts: Vec<Point2>,
    pub kept: Vec<bool>,
}

impl Touch {
    /// The closed tour base → kept points → base.
    pub fn path(&self, base: Point2) -> Vec<Point2> {
        assemble(base, &self.pts, &self.kept)
    }
}

/// A closed tour from `base` through the discs of radius `aim` round `centres`, in order,
/// starting from the points `pts`. Each kept point moves to its best place between its kept
/// neighbours, in sweeps until the points settle; then the points whose disc the path between
/// their neighbours crosses anyway are dropped (a point sitting on a straight run holds its
/// neighbours where they are, and moving one point at a time never frees it), and the rest
/// settle again, a few rounds. The shortest path of the rounds is kept, every target within
/// `aim` of it.
pub fn touch(base: Point2, centres: &[Point2], aim: Km, pts: Vec<Point2>) -> Touch {
    let n = centres.len();
    let mut t = Touch {
        pts,
        kept: vec![true; n],
    };
    let mut best: Option<(f64, Touch)> = None;
    for _ in 0..TOUCH_ROUNDS {
        settle_kept(base, centres, aim, &mut t);
        let dropped = drop_seen(base, centres, aim, &mut t);
        restore_missing(base, centres, aim, &mut t);
        on_path(base, centres, aim, &mut t);
        let len = crate::plan::exposure::path_length(&t.path(base)).0;
        if best.as_ref().is_none_or(|(l, _)| len < *l - 1e-9) {
            best = Some((len, t.clone()));
        }
        if !dropped {
            break;
        }
    }
    best.map_or(t, |b| b.1)
}

/// Sweeps of the kept points, each to its best place between its kept neighbours.
fn settle_kept(base: Point2, centres: &[Point2], aim: Km, t: &mut Touch) {
    let idx: Vec<usize> = (0..centres.len()).filter(|&i| t.kept[i]).collect();
    let m = idx.len();
    for _ in 0..OPTICAL_SWEEPS {
        let mut moved = 0.0_f64;
        for k in 0..m {
            let prev = if k == 0 { base } else { t.pts[idx[k - 1]] };
            let next = if k + 1 == m { base } else { t.pts[idx[k + 1]] };
            let i = idx[k];
            let p = best_point_on_disc(prev, next, centres[i], aim);
            moved = moved.max(p.distance(t.pts[i]).0);
            t.pts[i] = p;
        }
        if moved < 1e-4 {
            break;
        }
    }
}

/// Each dropped point onto the path between its kept neighbours, where that passes its target
/// closest, when that is within `aim` (else it stays: another part of the path sees it).
fn on_path(base: Point2, centres: &[Point2], aim: Km, t: &mut Touch) {
    let n = centres.len();
    let mut prev = base;
    let mut i = 0;
    while i < n {
        if t.kept[i] {
            prev = t.pts[i];
            i += 1;
            continue;
        }
        let j = (i..n).find(|&j| t.kept[j]).unwrap_or(n);
        let next = if j < n { t.pts[j] } else { base };
        for (p, &c) in t.pts[i..j].iter_mut().zip(&centres[i..j]) {
            let q = closest_on_segment(prev, next, c);
            if q.distance(c).0 <= aim.0 {
                *p = q;
            }
        }
        i = j;
    }
}

/// Drop kept points whose target the path sees without them. Only the target itself and
/// targets dropped earlier can lose sight by a removal: each removal checks them.
fn drop_seen(base: Point2, centres: &[Point2], aim: Km, t: &mut Touch) -> bool {
    let n = centres.len();
    let mut any = false;
    for i in 0..n {
        if !t.kept[i] {
            continue;
        }
        let prev = (0..i).rev().find(|&j| t.kept[j]);
        let next = (i + 1..n).find(|&j| t.kept[j]);
        let a = prev.map_or(base, |j| t.pts[j]);
        let b = next.map_or(base, |j| t.pts[j]);
        let lo = prev.map_or(0, |j| j + 1);
        let hi = next.unwrap_or(n);
        let seen = |k: usize| segment_distance(a, b, centres[k]) <= aim.0;
        if seen(i) && (lo..hi).filter(|&k| k != i && !t.kept[k]).all(seen) {
            t.kept[i] = false;
            any = true;
        }
    }
    any
}

/// Keep again every dropped point whose target the path no longer sees within `aim`.
fn restore_missing(base: Point2, centres: &[Point2], aim: Km, t: &mut Touch) {
    let n = centres.len();
    loop {
        let path = t.path(base);
        // Where each target's neighbourhood is on the path: after the kept points before it.
        let mut k = 0;
        let hint: Vec<usize> = t
            .kept
            .iter()
            .map(|&kept| {
                let h = k;
                k += usize::from(kept);
                h
            })
            .collect();
        let missing: Vec<usize> = (0..n)
            .filter(|&i| !t.kept[i] && !path_within(&path, centres[i], aim, hint[i]))
            .collect();
        if missing.is_empty() {
            return;
        }
        for i in missing {
            t.kept[i] = true;
        }
    }
}

/// The S-2 route through `targets` (in order) by the visit points of `touch` (its kept points
/// are the path's vertices), with the observations: where the path first comes within range.
pub fn optical_route_through(
    base: Point2,
    targets: &[&Target],
    range: Km,
    sensor: &str,
    touch: &Touch,
) -> SensorRoute {
    let centres: Vec<Point2> = targets.iter().map(|t| t.position).collect();
    let mut t = touch.clone();
    restore_missing(base, &centres, optical_aim(range), &mut t);
    let path = t.path(base);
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
    SensorRoute { path, observations }
}

/// The S-1 imaging leg's geometry: which side the swath looks to, the leg's offset from the
/// target (half the swath) and its half length.
#[derive(Clone, Copy, Debug)]
pub struct ImagingLeg {
    pub side: Side,
    pub offset: f64,
    pub half: f64,
}

impl ImagingLeg {
    pub fn new(side: Side, swath: Km, leg: Km) -> Self {
        ImagingLeg {
            side,
            offset: swath.0 / 2.0,
            half: leg.0 / 2.0,
        }
    }

    /// Start, midpoint and end of the leg imaging `target` flown along unit direction `d`.
    pub fn ends(&self, target: Point2, d: Point2) -> (Point2, Point2, Point2) {
        let side_vec = match self.side {
            Side::Right => Point2::new(d.y, -d.x),
            Side::Left => Point2::new(-d.y, d.x),
        };
        let t = target;
        let mid = Point2::new(
            t.x - side_vec.x * self.offset,
            t.y - side_vec.y * self.offset,
        );
        let h = self.half;
        (
            Point2::new(mid.x - d.x * h, mid.y - d.y * h),
            mid,
            Point2::new(mid.x + d.x * h, mid.y + d.y * h),
        )
    }

    /// How far every point of a leg imaging a target lies from it at most (its ends).
    pub fn reach(&self) -> f64 {
        (self.offset * self.offset + self.half * self.half).sqrt()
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
    let geo = ImagingLeg::new(side, swath, leg);
    let centres: Vec<Point2> = targets.iter().map(|t| t.position).collect();
    let dirs = imaging_headings(base, &centres, &geo);
    side_looking_along(base, targets, &geo, &dirs, sensor)
}

/// The headings (unit vectors) of the imaging legs over `centres` in order: along the flow
/// (previous leg end → next leg start, a few sweeps), then each refined ([`refine_headings`]).
pub fn imaging_headings(base: Point2, centres: &[Point2], geo: &ImagingLeg) -> Vec<Point2> {
    let n = centres.len();
    // Initial directions: along previous target → next target.
    let mut dirs: Vec<Point2> = (0..n)
        .map(|i| {
            let prev = if i == 0 { base } else { centres[i - 1] };
            let next = if i + 1 == n { base } else { centres[i + 1] };
            unit_or(sub(next, prev), sub(centres[i], prev))
        })
        .collect();
    for _ in 0..SWEEPS {
        for i in 0..n {
            let prev_end = if i == 0 {
                base
            } else {
                geo.ends(centres[i - 1], dirs[i - 1]).2
            };
            let next_start = if i + 1 == n {
                base
            } else {
                geo.ends(centres[i + 1], dirs[i + 1]).0
            };
            dirs[i] = unit_or(sub(next_start, prev_end), dirs[i]);
        }
    }
    refine_headings(base, centres, geo, &mut dirs);
    dirs
}

/// The flow direction is a good heading, not the best: the leg is offset from the target, so
/// turning it moves its ends. Each heading is refined where it shortens the way from the
/// previous leg's end to the next leg's start, a few sweeps; a heading changes only where
/// that is shorter, so the route never grows.
pub fn refine_headings(base: Point2, centres: &[Point2], geo: &ImagingLeg, dirs: &mut [Point2]) {
    let n = centres.len();
    for _ in 0..SWEEPS {
        for i in 0..n {
            let prev_end = if i == 0 {
                base
            } else {
                geo.ends(centres[i - 1], dirs[i - 1]).2
            };
            let next_start = if i + 1 == n {
                base
            } else {
                geo.ends(centres[i + 1], dirs[i + 1]).0
            };
            if let Some(d) = best_heading(prev_end, next_start, centres[i], geo, dirs[i]) {
                dirs[i] = d;
            }
        }
    }
}

/// The heading of the leg imaging `target` that shortens prev_end → leg → next_start below
/// what heading `d0` flies, if there is one.
pub fn best_heading(
    prev_end: Point2,
    next_start: Point2,
    target: Point2,
    geo: &ImagingLeg,
    d0: Point2,
) -> Option<Point2> {
    let cost = |th: f64| {
        let (s, _, e) = geo.ends(target, Point2::new(th.cos(), th.sin()));
        prev_end.distance(s).0 + e.distance(next_start).0
    };
    let th0 = d0.y.atan2(d0.x);
    let th = refine_angle(&cost, th0);
    (cost(th) < cost(th0) - 1e-12).then(|| Point2::new(th.cos(), th.sin()))
}

/// The S-1 route through `targets` (in order) with the legs flown along `dirs`.
pub fn side_looking_along(
    base: Point2,
    targets: &[&Target],
    geo: &ImagingLeg,
    dirs: &[Point2],
    sensor: &str,
) -> SensorRoute {
    let n = targets.len();
    let leg = 2.0 * geo.half;
    let mut path = vec![base];
    let mut along = 0.0;
    let mut observations = Vec::with_capacity(n);
    for (i, t) in targets.iter().enumerate() {
        let (s, mid, e) = geo.ends(t.position, dirs[i]);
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
            along_km: Km(along + leg / 2.0),
        });
        along += leg;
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
    let th = arc_min(a, b, c, r, lo, hi);
    let p = Point2::new(c.x + r * th.cos(), c.y + r * th.sin());
    // The search is safeguarded, but never worse than the arc's ends.
    [p, at_angle(c, r, lo), at_angle(c, r, hi)]
        .into_iter()
        .min_by(|x, y| f_at(a, b, *x).total_cmp(&f_at(a, b, *y)))
        .unwrap_or(p)
}

fn at_angle(c: Point2, r: f64, th: f64) -> Point2 {
    Point2::new(c.x + r * th.cos(), c.y + r * th.sin())
}

fn f_at(a: Point2, b: Point2, p: Point2) -> f64 {
    a.distance(p).0 + p.distance(b).0
}

/// The angle in `lo..=hi` where |a p| + |p b| is least, p = c + r (cos θ, sin θ) (unimodal
/// there): Newton's method on the derivative, kept inside a bracket that bisection narrows
/// whenever a Newton step would leave it. A dozen evaluations instead of golden section's fifty.
fn arc_min(a: Point2, b: Point2, c: Point2, r: f64, mut lo: f64, mut hi: f64) -> f64 {
    // f'(θ) and f''(θ), from the unit vectors g from a and from b to p.
    let derivs = |th: f64| {
        let (sn, cs) = th.sin_cos();
        let p = Point2::new(c.x + r * cs, c.y + r * sn);
        let dp = (-r * sn, r * cs);
        let (mut d1, mut d2) = (0.0, 0.0);
        for x in [a, b] {
            let (gx, gy) = (p.x - x.x, p.y - x.y);
            let len = (gx * gx + gy * gy).sqrt();
            if len < 1e-12 {
                continue;
            }
            let (ux, uy) = (gx / len, gy / len);
            let along = ux * dp.0 + uy * dp.1;
            d1 += along;
            // d²|p − x|/dθ² = (|p'|² − (g·p')²) / |p − x| + g·p'', with p'' = −r (cos, sin).
            d2 += (r * r - along * along) / len - r * (ux * cs + uy * sn);
        }
        (d1, d2)
    };
    let mut th = 0.5 * (lo + hi);
    for _ in 0..60 {
        let (d1, d2) = derivs(th);
        if d1 > 0.0 {
            hi = th;
        } else {
            lo = th;
        }
        let newton = th - d1 / d2;
        let next = if d2 > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - th).abs() < 1e-13 || hi - lo < 1e-13 {
            return next;
        }
        th = next;
    }
    th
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
    fn disc_point_is_the_best_of_a_fine_scan_of_the_circle() {
        let mut seed = 3u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 100.0
        };
        for _ in 0..200 {
            let (a, b, c) = (
                Point2::new(next(), next()),
                Point2::new(next(), next()),
                Point2::new(next(), next()),
            );
            let r = 1.0 + next() / 10.0;
            let f = |p: Point2| a.distance(p).0 + p.distance(b).0;
            let p = best_point_on_disc(a, b, c, Km(r));
            assert!(p.distance(c).0 <= r + 1e-9);
            let scan = (0..7200)
                .map(|k| {
                    let th = k as f64 * std::f64::consts::TAU / 7200.0;
                    f(Point2::new(c.x + r * th.cos(), c.y + r * th.sin()))
                })
                .fold(f64::INFINITY, f64::min);
            assert!(f(p) <= scan + 1e-9, "{} against {scan}", f(p));
        }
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
