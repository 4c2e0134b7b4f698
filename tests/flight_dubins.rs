//! Dubins lengths against an independent computation, chord sampling against the curve, and
//! the heading DP against the Euclidean lower bound.

#[path = "flight_common/mod.rs"]
mod common;

use sortie::flight::dubins::{Dubins, Pose, max_chord_angle};
use sortie::flight::headings::{Waypoint, plan_route};
use sortie::flight::{FlightOptions, fly_sortie};
use std::f64::consts::{PI, TAU};

/// A small deterministic generator (tests need no crate for this).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn m2pi(a: f64) -> f64 {
    a.rem_euclid(TAU)
}

/// Shortest Dubins length from circle geometry (tangent lines between turning circles),
/// written from first principles, independent of the crate.
fn reference_length(a: Pose, b: Pose, r: f64) -> f64 {
    let left = |p: Pose| (p.x - r * p.heading.sin(), p.y + r * p.heading.cos());
    let right = |p: Pose| (p.x + r * p.heading.sin(), p.y - r * p.heading.cos());
    let mut best = f64::INFINITY;
    let (h0, h1) = (a.heading, b.heading);
    // LSL and RSR: outer tangents, straight heading = centre-to-centre direction.
    for (c0, c1, l) in [(left(a), left(b), true), (right(a), right(b), false)] {
        let (dx, dy) = (c1.0 - c0.0, c1.1 - c0.1);
        let th = dy.atan2(dx);
        let d = dx.hypot(dy);
        let arcs = if l {
            m2pi(th - h0) + m2pi(h1 - th)
        } else {
            m2pi(h0 - th) + m2pi(th - h1)
        };
        best = best.min(r * arcs + d);
    }
    // LSR and RSL: inner tangents, need the circles 2r apart.
    for (c0, c1, l) in [(left(a), right(b), true), (right(a), left(b), false)] {
        let (dx, dy) = (c1.0 - c0.0, c1.1 - c0.1);
        let d2 = dx * dx + dy * dy;
        if d2 < 4.0 * r * r {
            continue;
        }
        let s = (d2 - 4.0 * r * r).sqrt();
        let phi = dy.atan2(dx);
        let (th, arcs) = if l {
            let th = phi + (2.0 * r).atan2(s);
            (th, m2pi(th - h0) + m2pi(th - h1))
        } else {
            let th = phi - (2.0 * r).atan2(s);
            (th, m2pi(h0 - th) + m2pi(h1 - th))
        };
        let _ = th;
        best = best.min(r * arcs + s);
    }
    // RLR and LRL: a middle circle tangent to both end circles.
    for (c0, c1, first_right) in [(right(a), right(b), true), (left(a), left(b), false)] {
        let (dx, dy) = (c1.0 - c0.0, c1.1 - c0.1);
        let d = dx.hypot(dy);
        if d > 4.0 * r || d < 1e-12 {
            continue;
        }
        let h = ((2.0 * r).powi(2) - (d / 2.0).powi(2)).max(0.0).sqrt();
        let (mx, my) = (c0.0 + dx / 2.0, c0.1 + dy / 2.0);
        for sgn in [1.0, -1.0] {
            let c2 = (mx - sgn * h * dy / d, my + sgn * h * dx / d);
            let q1 = ((c0.0 + c2.0) / 2.0, (c0.1 + c2.1) / 2.0);
            let q2 = ((c2.0 + c1.0) / 2.0, (c2.1 + c1.1) / 2.0);
            // Heading at a point p of a circle centred c: ±90° from the radius direction.
            let ang = |p: (f64, f64), c: (f64, f64)| (p.1 - c.1).atan2(p.0 - c.0);
            let arcs = if first_right {
                let t1 = ang(q1, c0) - PI / 2.0; // right circle: heading = radius dir − 90°
                let t2 = ang(q2, c2) + PI / 2.0; // left circle: heading = radius dir + 90°
                m2pi(h0 - t1) + m2pi(t2 - t1) + m2pi(t2 - h1)
            } else {
                let t1 = ang(q1, c0) + PI / 2.0;
                let t2 = ang(q2, c2) - PI / 2.0;
                m2pi(t1 - h0) + m2pi(t1 - t2) + m2pi(h1 - t2)
            };
            best = best.min(r * arcs);
        }
    }
    best
}

#[test]
fn lengths_agree_with_an_independent_computation_to_a_micrometre() {
    let mut rng = Lcg(7);
    let r = 70.0;
    let mut kinds = std::collections::BTreeSet::new();
    for _ in 0..2000 {
        // Mostly tight (CCC paths appear when the poses are within 4r), some far.
        let spread = if rng.next() < 0.5 { 300.0 } else { 5000.0 };
        let a = Pose::new(
            rng.range(-spread, spread),
            rng.range(-spread, spread),
            rng.range(0.0, TAU),
        );
        let b = Pose::new(
            rng.range(-spread, spread),
            rng.range(-spread, spread),
            rng.range(0.0, TAU),
        );
        let d = Dubins::shortest(a, b, r);
        let reference = reference_length(a, b, r);
        assert!(
            (d.length() - reference).abs() < 1e-6,
            "{a:?} -> {b:?}: crate {} vs reference {reference}",
            d.length()
        );
        // And the path really ends at the target pose.
        let end = d.sample(d.length());
        assert!((end.x - b.x).hypot(end.y - b.y) < 1e-6);
        assert!(m2pi(end.heading - b.heading).min(TAU - m2pi(end.heading - b.heading)) < 1e-9);
        kinds.insert(format!("{:?}", d.pieces().map(|p| p.0)));
    }
    assert_eq!(kinds.len(), 6, "all six words exercised: {kinds:?}");
}

/// Distance from point p to segment ab.
fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[test]
fn flown_polyline_stays_within_the_tolerance_of_the_curve() {
    let plan = common::plan();
    for tol in [5.0, 1.0, 20.0] {
        let opts = FlightOptions {
            arc_tolerance: sortie::units::Metres(tol),
            ..Default::default()
        };
        for s in &plan.sorties {
            let f = fly_sortie(&plan.scenario, s, &opts).unwrap();
            let poly: Vec<[f64; 2]> = f
                .points
                .iter()
                .map(|p| {
                    let q = f.plane.to_local(p.latlon);
                    [q.x * 1000.0, q.y * 1000.0]
                })
                .collect();
            // The curve (drawn in the sortie's own plane): base → climb-out straight, then the Dubins legs, sampled every 0.25 m.
            let mut curve = vec![poly[0]];
            let p0 = f.route.poses[0];
            curve.push([p0.x, p0.y]);
            for leg in &f.route.legs {
                let n = (leg.length() / 0.25).ceil() as usize;
                for i in 0..=n {
                    let q = leg.sample(leg.length() * i as f64 / n as f64);
                    curve.push([q.x, q.y]);
                }
            }
            let curve_segs: Vec<_> = curve.windows(2).collect();
            for c in &curve {
                let d = poly
                    .windows(2)
                    .map(|w| seg_dist(*c, w[0], w[1]))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    d <= tol + 1e-6,
                    "{} tol {tol}: curve point {c:?} is {d} m off the polyline",
                    s.id
                );
            }
            for p in &poly {
                let d = curve_segs
                    .iter()
                    .map(|w| seg_dist(*p, w[0], w[1]))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    d <= tol + 1e-6,
                    "{} tol {tol}: polyline point {p:?} is {d} m off the curve",
                    s.id
                );
            }
            // Long straights get no extra points: no two consecutive chords longer than the
            // longest chord an arc may have, unless collinear.
            let chord = 2.0 * 70.0 * (max_chord_angle(tol * 0.8, 70.0) / 2.0).sin() + 1e-6;
            for (i, w) in poly.windows(3).enumerate() {
                let (a, b) = (seg_len(w[0], w[1]), seg_len(w[1], w[2]));
                if a > chord + 1.0 && b > chord + 1.0 {
                    // Both legs straight: the middle point must be a plan point, not an arc point.
                    assert_ne!(f.points[i + 1].kind, sortie::flight::PointKind::Arc);
                }
            }
            let flown: f64 = poly.windows(2).map(|w| seg_len(w[0], w[1])).sum();
            assert!(
                flown >= f.straight_length.0 * 1000.0 - 1e-6,
                "{}: flown {flown} < straight",
                s.id
            );
            assert!(f.dubins_length.0 * 1000.0 >= flown - 1e-6);
        }
    }
}

fn seg_len(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// Ten tight layouts: eight points in a 2 km square in nearest-neighbour order, closed.
fn tight_layouts() -> Vec<Vec<[f64; 2]>> {
    let mut rng = Lcg(42);
    (0..10)
        .map(|_| {
            let mut pts: Vec<[f64; 2]> = (0..8)
                .map(|_| [rng.range(0.0, 2000.0), rng.range(0.0, 2000.0)])
                .collect();
            let mut tour = vec![pts.remove(0)];
            while !pts.is_empty() {
                let last = tour[tour.len() - 1];
                let (i, _) = pts
                    .iter()
                    .enumerate()
                    .min_by(|a, b| seg_len(last, *a.1).total_cmp(&seg_len(last, *b.1)))
                    .unwrap();
                tour.push(pts.remove(i));
            }
            tour.push(tour[0]);
            tour
        })
        .collect()
}

/// Naive headings: at every point, head for the next one (the last keeps its incoming leg).
fn naive_length(tour: &[[f64; 2]], r: f64) -> f64 {
    let h = |j: usize| {
        let (a, b) = if j + 1 < tour.len() {
            (tour[j], tour[j + 1])
        } else {
            (tour[j - 1], tour[j])
        };
        (b[1] - a[1]).atan2(b[0] - a[0])
    };
    (0..tour.len() - 1)
        .map(|i| {
            Dubins::shortest(
                Pose::new(tour[i][0], tour[i][1], h(i)),
                Pose::new(tour[i + 1][0], tour[i + 1][1], h(i + 1)),
                r,
            )
            .length()
        })
        .sum()
}

#[test]
fn heading_dp_nears_the_euclidean_bound_on_tight_layouts() {
    let r = 70.0;
    let layouts = tight_layouts();
    let euclid: f64 = layouts
        .iter()
        .map(|t| t.windows(2).map(|w| seg_len(w[0], w[1])).sum::<f64>())
        .sum();
    let naive: f64 = layouts.iter().map(|t| naive_length(t, r)).sum();
    println!("tight 2 km layouts (10 × 8 points), r = 70 m, excess over the Euclidean bound:");
    println!(
        "  naive (head for the next point): +{:.1} %",
        (naive / euclid - 1.0) * 100.0
    );
    for k in [8, 16, 32] {
        let dp: f64 = layouts
            .iter()
            .map(|t| {
                let wps: Vec<Waypoint> = t
                    .iter()
                    .map(|p| Waypoint {
                        x: p[0],
                        y: p[1],
                        fixed_heading: None,
                    })
                    .collect();
                plan_route(&wps, r, k, 0.0).length()
            })
            .sum();
        println!(
            "  DP, {k:>2} sampled headings:        +{:.1} %",
            (dp / euclid - 1.0) * 100.0
        );
        assert!(dp >= euclid - 1e-6);
        assert!(dp < naive);
        if k >= 16 {
            assert!(
                dp / euclid - 1.0 < 0.03,
                "DP with {k} headings is {:.1} % over",
                (dp / euclid - 1.0) * 100.0
            );
        }
    }
}
