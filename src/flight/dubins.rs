//! Shortest Dubins paths between poses of the local plane, and their polyline for an autopilot.
//!
//! The path itself comes from the `dubins_paths` crate (the six words LSL … LRL, shortest of
//! them); this module adds what the crate does not: metres and headings in the project's
//! frame, a guard against a rounding artefact, and the sampling of arcs into chords whose
//! distance from the arc stays under a tolerance.
//!
//! Frame: poses are in metres east/north of the scenario origin (the local plane × 1000), the
//! heading in radians counter-clockwise from east (the crate's convention; a left turn raises
//! it).
//!
//! Why the guard: two poses on one line with one heading ask for a pure straight, but the
//! crate's `mod2pi` can turn an arc of −1e−16 rad into one of 2π, i.e. a full circle flown for
//! nothing. Arcs within 1e−9 of a full turn are set to zero when the path still ends on the
//! target pose, which is the only case where such an arc is not really meant.

use dubins_paths::f64::{DubinsPath, PosRot};
use dubins_paths::{PathType, SegmentType};
use std::f64::consts::TAU;

/// A position (metres, local plane) and a heading (radians, CCW from east).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
}

impl Pose {
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Pose { x, y, heading }
    }

    fn to_crate(self) -> PosRot {
        PosRot::from_floats(self.x, self.y, self.heading)
    }

    /// The pose `d` metres straight ahead.
    pub fn ahead(self, d: f64) -> Pose {
        Pose::new(
            self.x + d * self.heading.cos(),
            self.y + d * self.heading.sin(),
            self.heading,
        )
    }
}

/// One piece of a Dubins path.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Piece {
    Left,
    Straight,
    Right,
}

/// The shortest Dubins path from one pose to another for a turn radius.
#[derive(Clone, Debug)]
pub struct Dubins {
    path: DubinsPath,
}

/// How far (metres) a path may end from its target pose before it is taken as wrong.
const END_SLACK_M: f64 = 1e-6;

impl Dubins {
    /// The shortest of the six Dubins words from `from` to `to` at `radius_m` (> 0).
    pub fn shortest(from: Pose, to: Pose, radius_m: f64) -> Dubins {
        let (q0, q1) = (from.to_crate(), to.to_crate());
        // CSC words always exist, so the search over all six words cannot fail; should it
        // ever, the CSC search is the fallback that cannot.
        let path = DubinsPath::shortest_from(q0, q1, radius_m)
            .or_else(|_| DubinsPath::shortest_in(q0, q1, radius_m, &PathType::CSC))
            .unwrap_or(DubinsPath {
                qi: q0,
                rho: radius_m,
                param: [0.0, from_to_distance(from, to) / radius_m, 0.0],
                path_type: PathType::LSL,
            });
        let mut fixed = path;
        let mut changed = false;
        for p in fixed.param.iter_mut() {
            if *p > TAU - 1e-9 {
                *p = 0.0;
                changed = true;
            }
        }
        let d = Dubins { path: fixed };
        if changed && d.end_error(to) < END_SLACK_M {
            d
        } else {
            Dubins { path }
        }
    }

    fn end_error(&self, to: Pose) -> f64 {
        let e = self.path.endpoint();
        (e.x() - to.x).hypot(e.y() - to.y)
    }

    /// Length in metres.
    pub fn length(&self) -> f64 {
        self.path.length()
    }

    pub fn radius(&self) -> f64 {
        self.path.rho
    }

    /// The word, e.g. `[Left, Straight, Right]`, with the length (metres) of each piece.
    pub fn pieces(&self) -> [(Piece, f64); 3] {
        let types = self.path.path_type.to_segment_types();
        let mut out = [(Piece::Straight, 0.0); 3];
        for (i, t) in types.iter().enumerate() {
            let piece = match t {
                SegmentType::L => Piece::Left,
                SegmentType::S => Piece::Straight,
                SegmentType::R => Piece::Right,
            };
            out[i] = (piece, self.path.param[i] * self.path.rho);
        }
        out
    }

    /// The pose `s` metres along the path (0 ≤ s ≤ length).
    pub fn sample(&self, s: f64) -> Pose {
        let q = self.path.sample(s.clamp(0.0, self.length()));
        Pose::new(q.x(), q.y(), q.rot())
    }

    /// Points (metres) after the start, ending with the end point, such that the polyline
    /// from the start through them stays within `tolerance_m` of the path: arcs become equal
    /// chords whose sagitta is at most `sagitta_m`, straights no extra points.
    pub fn polyline(&self, sagitta_m: f64) -> Vec<[f64; 2]> {
        let r = self.radius();
        let max_angle = max_chord_angle(sagitta_m, r);
        let mut out = Vec::new();
        let mut s0 = 0.0;
        for (piece, len) in self.pieces() {
            if len <= 0.0 {
                continue;
            }
            let n = match piece {
                Piece::Straight => 1,
                Piece::Left | Piece::Right => ((len / r) / max_angle).ceil().max(1.0) as usize,
            };
            for j in 1..=n {
                let p = self.sample(s0 + len * j as f64 / n as f64);
                out.push([p.x, p.y]);
            }
            s0 += len;
        }
        out
    }
}

fn from_to_distance(a: Pose, b: Pose) -> f64 {
    (b.x - a.x).hypot(b.y - a.y)
}

/// The largest angle (radians) an arc of radius `r` may span under one chord whose sagitta
/// (greatest distance from the arc) is `sagitta`: r(1 − cos(φ/2)) = sagitta. Capped at an
/// eighth of a turn, so that a coarse tolerance still gives an autopilot eight points per full
/// turn and a chord's turn exceeds (chord / r) by at most 2.6 % ((φ/2) / sin(φ/2)).
pub fn max_chord_angle(sagitta: f64, r: f64) -> f64 {
    let c = 1.0 - (sagitta / r).min(1.0);
    (2.0 * c.acos()).clamp(1e-3, std::f64::consts::FRAC_PI_4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collinear_poses_give_a_straight_not_a_loop() {
        let h = 0.3f64;
        let a = Pose::new(0.0, 0.0, h);
        let b = a.ahead(1234.5);
        let d = Dubins::shortest(a, b, 70.0);
        assert!((d.length() - 1234.5).abs() < 1e-6, "{}", d.length());
        assert_eq!(d.polyline(4.0).len(), 1);
    }

    #[test]
    fn chords_hug_the_arc() {
        // A half turn: start east-bound, end west-bound 140 m north.
        let d = Dubins::shortest(Pose::new(0.0, 0.0, 0.0), Pose::new(0.0, 140.0, PI), 70.0);
        assert!((d.length() - PI * 70.0).abs() < 1e-6);
        let pts = d.polyline(4.0);
        let centre = [0.0, 70.0];
        let phi = max_chord_angle(4.0, 70.0);
        assert_eq!(pts.len(), (PI / phi).ceil() as usize);
        let mut prev = [0.0, 0.0];
        for p in pts {
            let mid = [(p[0] + prev[0]) / 2.0, (p[1] + prev[1]) / 2.0];
            let sag = 70.0 - (mid[0] - centre[0]).hypot(mid[1] - centre[1]);
            assert!(sag <= 4.0 + 1e-9 && sag > 0.0, "{sag}");
            prev = p;
        }
    }

    use std::f64::consts::PI;
}
