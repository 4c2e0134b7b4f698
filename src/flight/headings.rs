//! The heading at every point a sortie must pass: dynamic programming over sampled headings.
//!
//! A fixed-wing aircraft passes each point with some heading, and the Dubins paths between
//! consecutive poses depend on all of them. Choosing each heading on its own (towards the
//! next point, or the bisector) loses about a quarter of the length on tight layouts; the
//! exact optimum is a hard continuous problem. The known good compromise, and what this module
//! does: give every free point `k` evenly spaced candidate headings plus the three natural
//! ones (along the incoming leg, along the outgoing leg, their bisector — which make long
//! straight legs exact), and pick the sequence minimising the sum of shortest Dubins lengths by
//! dynamic programming, O(n·k²) Dubins evaluations.
//!
//! A point may carry a fixed heading (an imaging leg that must be flown straight); it then has
//! that one candidate. The first point may be displaced `ahead` along its heading (the take-off
//! climb-out), so that the DP prices the climb-out in the heading it chooses.

use super::dubins::{Dubins, Pose};
use std::f64::consts::TAU;

/// A point the path must pass, metres in the local plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    pub x: f64,
    pub y: f64,
    pub fixed_heading: Option<f64>,
}

/// The chosen poses (the first one already displaced ahead) and the path between each pair.
#[derive(Clone, Debug)]
pub struct Route {
    pub poses: Vec<Pose>,
    pub legs: Vec<Dubins>,
}

impl Route {
    /// Sum of the Dubins legs, metres (without the climb-out).
    pub fn length(&self) -> f64 {
        self.legs.iter().map(Dubins::length).sum()
    }
}

fn direction(a: &Waypoint, b: &Waypoint) -> Option<f64> {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    (dx.hypot(dy) > 1e-9).then(|| dy.atan2(dx))
}

fn candidates(points: &[Waypoint], i: usize, k: usize) -> Vec<f64> {
    if let Some(h) = points[i].fixed_heading {
        return vec![h];
    }
    let mut out: Vec<f64> = (0..k).map(|j| TAU * j as f64 / k as f64).collect();
    let incoming = i
        .checked_sub(1)
        .and_then(|p| direction(&points[p], &points[i]));
    let outgoing = points.get(i + 1).and_then(|n| direction(&points[i], n));
    out.extend(incoming);
    out.extend(outgoing);
    if let (Some(a), Some(b)) = (incoming, outgoing) {
        let (s, c) = (a.sin() + b.sin(), a.cos() + b.cos());
        if s.hypot(c) > 1e-9 {
            out.push(s.atan2(c));
        }
    }
    out
}

/// Choose headings for `points` (at least two) at `radius_m`, with `k` sampled headings per
/// free point; the first pose is moved `ahead_m` along its heading.
pub fn plan_route(points: &[Waypoint], radius_m: f64, k: usize, ahead_m: f64) -> Route {
    let k = k.max(1);
    let cands: Vec<Vec<f64>> = (0..points.len())
        .map(|i| candidates(points, i, k))
        .collect();
    let pose = |i: usize, j: usize| {
        let p = Pose::new(points[i].x, points[i].y, cands[i][j]);
        if i == 0 { p.ahead(ahead_m) } else { p }
    };
    // cost[j]: shortest length to reach point i with heading j; back[i][j]: predecessor.
    let mut cost = vec![0.0; cands[0].len()];
    let mut back: Vec<Vec<usize>> = vec![Vec::new()];
    for (i, here) in cands.iter().enumerate().skip(1) {
        let mut next = vec![f64::INFINITY; here.len()];
        let mut from = vec![0usize; here.len()];
        for (j, slot) in next.iter_mut().enumerate() {
            let to = pose(i, j);
            for (p, c) in cost.iter().enumerate() {
                let total = c + Dubins::shortest(pose(i - 1, p), to, radius_m).length();
                if total < *slot {
                    *slot = total;
                    from[j] = p;
                }
            }
        }
        cost = next;
        back.push(from);
    }
    let mut j = cost
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(j, _)| j);
    let mut chosen = vec![0usize; points.len()];
    for i in (0..points.len()).rev() {
        chosen[i] = j;
        if i > 0 {
            j = back[i][j];
        }
    }
    let poses: Vec<Pose> = (0..points.len()).map(|i| pose(i, chosen[i])).collect();
    let legs = poses
        .windows(2)
        .map(|w| Dubins::shortest(w[0], w[1], radius_m))
        .collect();
    Route { poses, legs }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(x: f64, y: f64) -> Waypoint {
        Waypoint {
            x,
            y,
            fixed_heading: None,
        }
    }

    #[test]
    fn long_straight_legs_cost_their_length() {
        let pts = [wp(0.0, 0.0), wp(10_000.0, 0.0), wp(20_000.0, 0.0)];
        let r = plan_route(&pts, 70.0, 16, 0.0);
        assert!((r.length() - 20_000.0).abs() < 1e-6, "{}", r.length());
    }

    #[test]
    fn fixed_headings_are_kept() {
        let mut pts = vec![wp(0.0, 0.0), wp(1000.0, 0.0), wp(1000.0, 1000.0)];
        pts[1].fixed_heading = Some(1.0);
        let r = plan_route(&pts, 70.0, 16, 0.0);
        assert_eq!(r.poses[1].heading, 1.0);
    }
}
