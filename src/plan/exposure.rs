//! Exposure: how much of a flown polyline lies inside any radar's detection disc (the paper's
//! t1, Eq. 1–6) and how much outside (t2, Eq. 11).
//!
//! Computed exactly, not sampled: for each straight segment the parameter intervals inside
//! each radar's disc come from the circle–segment intersection (a quadratic in the segment
//! parameter); the intervals of all radars are merged, so flying where two discs overlap is
//! counted once (the union of discs), and the inside length is their total length. Time is
//! length over cruise speed (the planner flies at constant speed).

use crate::scenario::Radar;
use crate::units::{Hours, Km, KmPerHour, Point2};

/// Length of `path` inside the union of the radars' discs.
pub fn inside_length(path: &[Point2], radars: &[Radar]) -> Km {
    path.windows(2)
        .map(|w| w[0].distance(w[1]) * share_inside(w[0], w[1], radars))
        .sum()
}

/// The share (0..1) of segment a→b inside the union of the radars' discs; 0 for a point.
pub fn share_inside(a: Point2, b: Point2, radars: &[Radar]) -> f64 {
    let mut intervals: Vec<(f64, f64)> = radars
        .iter()
        .filter_map(|r| segment_in_disc(a, b, r.position, r.radius))
        .collect();
    union_length(&mut intervals)
}

/// Time spent inside and outside radar range flying `path` at `speed`: (t1, t2).
pub fn exposure(path: &[Point2], radars: &[Radar], speed: KmPerHour) -> (Hours, Hours) {
    let inside = inside_length(path, radars);
    let total = path_length(path);
    (inside / speed, (total - inside) / speed)
}

/// Euclidean length of a polyline in the local plane.
pub fn path_length(path: &[Point2]) -> Km {
    path.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// The parameter interval `[t0, t1]` ⊂ [0, 1] of segment a→b inside the disc (centre, radius).
pub fn segment_in_disc(a: Point2, b: Point2, centre: Point2, radius: Km) -> Option<(f64, f64)> {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let (fx, fy) = (a.x - centre.x, a.y - centre.y);
    let qa = dx * dx + dy * dy;
    if qa == 0.0 {
        return None;
    }
    let qb = 2.0 * (fx * dx + fy * dy);
    let qc = fx * fx + fy * fy - radius.0 * radius.0;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc <= 0.0 {
        return None;
    }
    let s = disc.sqrt();
    // The numerically stable pair of roots (signum(0) is 1, so q is never 0 here).
    let q = -0.5 * (qb + qb.signum() * s);
    let (mut t0, mut t1) = (q / qa, qc / q);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    let (t0, t1) = (t0.max(0.0), t1.min(1.0));
    (t0 < t1).then_some((t0, t1))
}

fn union_length(iv: &mut [(f64, f64)]) -> f64 {
    iv.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut total = 0.0;
    let mut cur: Option<(f64, f64)> = None;
    for &(s, e) in iv.iter() {
        match cur {
            Some((cs, ce)) if s <= ce => cur = Some((cs, ce.max(e))),
            Some((cs, ce)) => {
                total += ce - cs;
                cur = Some((s, e));
            }
            None => cur = Some((s, e)),
        }
    }
    if let Some((cs, ce)) = cur {
        total += ce - cs;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    fn radar(x: f64, y: f64, r: f64) -> Radar {
        Radar {
            position: Point2::new(x, y),
            radius: Km(r),
        }
    }

    #[test]
    fn chord_through_the_centre_is_a_diameter() {
        let path = [Point2::new(-200.0, 0.0), Point2::new(200.0, 0.0)];
        let inside = inside_length(&path, &[radar(0.0, 0.0, 70.0)]);
        assert!((inside.0 - 140.0).abs() < 1e-9);
    }

    #[test]
    fn off_centre_chord_and_overlap_counted_once() {
        // y = 30 crosses a 70 km disc on a chord of 2·sqrt(70² − 30²).
        let path = [Point2::new(-500.0, 30.0), Point2::new(500.0, 30.0)];
        let one = inside_length(&path, &[radar(0.0, 0.0, 70.0)]).0;
        assert!((one - 2.0 * (70.0f64 * 70.0 - 900.0).sqrt()).abs() < 1e-9);
        // Two identical radars: still one chord.
        let two = inside_length(&path, &[radar(0.0, 0.0, 70.0), radar(0.0, 0.0, 70.0)]).0;
        assert!((two - one).abs() < 1e-9);
        // Two overlapping discs 100 km apart on the line y = 0: union is 240 km.
        let line = [Point2::new(-500.0, 0.0), Point2::new(500.0, 0.0)];
        let u = inside_length(&line, &[radar(0.0, 0.0, 70.0), radar(100.0, 0.0, 70.0)]).0;
        assert!((u - 240.0).abs() < 1e-9);
    }

    #[test]
    fn segment_starting_inside_and_missing() {
        let path = [Point2::new(0.0, 0.0), Point2::new(100.0, 0.0)];
        assert!((inside_length(&path, &[radar(0.0, 0.0, 70.0)]).0 - 70.0).abs() < 1e-9);
        let miss = [Point2::new(-100.0, 80.0), Point2::new(100.0, 80.0)];
        assert_eq!(inside_length(&miss, &[radar(0.0, 0.0, 70.0)]).0, 0.0);
        let (t1, t2) = exposure(&path, &[radar(0.0, 0.0, 70.0)], KmPerHour(200.0));
        assert!((t1.0 - 0.35).abs() < 1e-12 && (t2.0 - 0.15).abs() < 1e-12);
    }
}
