//! Levels 2 and 4 (Algorithm 1, steps 2 and 4): the global route of a cluster between its
//! subgroups, and the local route inside each subgroup from its entry to its exit, both with
//! the route engine ([`crate::plan::aco`]). The result is the order in which one sortie
//! meets the cluster's targets; the sensor geometry ([`crate::plan::sensors`]) turns it into a
//! flown polyline.
//!
//! The global route is a closed tour over the base and the subgroups' representative points
//! (the paper's "subgroups as points"). A closed tour can be flown either way round; both ways
//! are tried with their own entries, exits and local routes, and the shorter kept.

use crate::plan::aco::{self, DenseCosts, Params, Shape};
use crate::plan::entry_exit::entries_exits;
use crate::units::Point2;

/// The order in which one sortie from a base meets a cluster's targets.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetOrder {
    /// Subgroup indices (into the slices given) in visiting order.
    pub subgroups: Vec<usize>,
    /// (subgroup, target) indices in visiting order.
    pub targets: Vec<(usize, usize)>,
    /// Tour length base → subgroup points → base (the paper's "external mileage"), km.
    pub external_km: f64,
}

/// A deterministic seed for one engine call, from the plan's seed and the call's identity.
pub fn mix_seed(seed: u64, parts: &[u64]) -> u64 {
    let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
    for &p in parts {
        h = splitmix(h ^ p.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    }
    h
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The global order of `reps` (subgroup points) in a closed tour from `base`.
pub fn global_order(
    base: Point2,
    reps: &[Point2],
    params: &Params,
    stop: &(dyn Fn() -> bool + Sync),
) -> Vec<usize> {
    if reps.len() <= 1 {
        return (0..reps.len()).collect();
    }
    let mut pts = Vec::with_capacity(reps.len() + 1);
    pts.push(base);
    pts.extend_from_slice(reps);
    let costs = DenseCosts::euclidean(&pts);
    match aco::solve(&costs, Shape::Closed, params, stop) {
        Ok(sol) => {
            let start = sol.order.iter().position(|&o| o == 0).unwrap_or(0);
            let mut order: Vec<usize> = sol.order[start..]
                .iter()
                .chain(&sol.order[..start])
                .filter(|&&o| o != 0)
                .map(|&o| o - 1)
                .collect();
            order.dedup();
            order
        }
        Err(_) => (0..reps.len()).collect(),
    }
}

/// The local order of `targets` from `entry` to `exit`.
pub fn local_order(
    targets: &[Point2],
    entry: usize,
    exit: usize,
    params: &Params,
    stop: &(dyn Fn() -> bool + Sync),
) -> Vec<usize> {
    match targets.len() {
        0 => vec![],
        1 => vec![0],
        2 => vec![entry, exit],
        _ => {
            let costs = DenseCosts::euclidean(targets);
            aco::solve(
                &costs,
                Shape::Path {
                    start: entry,
                    end: exit,
                },
                params,
                stop,
            )
            .map(|s| s.order)
            .unwrap_or_else(|_| {
                let mut o = vec![entry];
                o.extend((0..targets.len()).filter(|&i| i != entry && i != exit));
                o.push(exit);
                o
            })
        }
    }
}

/// Levels 2–4 for one cluster and one base: global route, entries and exits, local routes.
/// `local(g, entry, exit)` gives subgroup g's target order from entry to exit (the caller
/// caches it: the same subgroup is entered the same way from many bases and cluster cuts).
pub fn target_order(
    base: Point2,
    reps: &[Point2],
    targets: &[Vec<Point2>],
    params: &Params,
    stop: &(dyn Fn() -> bool + Sync),
    local: &(dyn Fn(usize, usize, usize) -> Vec<usize> + Sync),
) -> TargetOrder {
    let forward = global_order(base, reps, params, stop);
    let mut backward = forward.clone();
    backward.reverse();
    let mut best: Option<(f64, TargetOrder)> = None;
    for order in [forward, backward] {
        let sub_targets: Vec<Vec<Point2>> = order.iter().map(|&g| targets[g].clone()).collect();
        let sub_reps: Vec<Point2> = order.iter().map(|&g| reps[g]).collect();
        let ee = entries_exits(base, &sub_targets, &sub_reps);
        let mut seq = Vec::new();
        for (k, &g) in order.iter().enumerate() {
            let (entry, exit) = ee[k];
            for t in local(g, entry, exit) {
                seq.push((g, t));
            }
        }
        let mut len = 0.0;
        let mut prev = base;
        for &(g, t) in &seq {
            len += prev.distance(targets[g][t]).0;
            prev = targets[g][t];
        }
        len += prev.distance(base).0;
        let external_km = tour_length(base, order.iter().map(|&g| reps[g]));
        if best.as_ref().is_none_or(|(l, _)| len < *l - 1e-9) {
            best = Some((
                len,
                TargetOrder {
                    subgroups: order,
                    targets: seq,
                    external_km,
                },
            ));
        }
    }
    best.map(|b| b.1).unwrap_or(TargetOrder {
        subgroups: vec![],
        targets: vec![],
        external_km: 0.0,
    })
}

/// Length of the closed tour base → points → base.
pub fn tour_length(base: Point2, points: impl Iterator<Item = Point2>) -> f64 {
    let mut len = 0.0;
    let mut prev = base;
    for p in points {
        len += prev.distance(p).0;
        prev = p;
    }
    len + prev.distance(base).0
}

/// The shortest closed tour from `base` through `points` by Held–Karp dynamic programming,
/// when there are at most `max` points (2^n · n² work); `None` beyond.
pub fn exact_tour(base: Point2, points: &[Point2], max: usize) -> Option<f64> {
    let n = points.len();
    if n > max {
        return None;
    }
    if n == 0 {
        return Some(0.0);
    }
    let full = 1usize << n;
    let mut dp = vec![f64::INFINITY; full * n];
    for j in 0..n {
        dp[(1 << j) * n + j] = base.distance(points[j]).0;
    }
    for mask in 1..full {
        for j in 0..n {
            let cur = dp[mask * n + j];
            if mask & (1 << j) == 0 || !cur.is_finite() {
                continue;
            }
            for k in 0..n {
                if mask & (1 << k) != 0 {
                    continue;
                }
                let m2 = mask | (1 << k);
                let c = cur + points[j].distance(points[k]).0;
                if c < dp[m2 * n + k] {
                    dp[m2 * n + k] = c;
                }
            }
        }
    }
    (0..n)
        .map(|j| dp[(full - 1) * n + j] + points[j].distance(base).0)
        .min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn held_karp_finds_the_square() {
        let base = Point2::new(0.0, 0.0);
        let pts = [
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 1.0),
            Point2::new(1.0, 0.0),
        ];
        assert!((exact_tour(base, &pts, 12).unwrap_or(0.0) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn target_order_visits_every_target_once() {
        let base = Point2::new(0.0, 0.0);
        let targets = vec![
            vec![Point2::new(50.0, 0.0), Point2::new(52.0, 1.0)],
            vec![Point2::new(0.0, 50.0)],
            vec![
                Point2::new(40.0, 40.0),
                Point2::new(41.0, 42.0),
                Point2::new(43.0, 39.0),
            ],
        ];
        let reps = vec![
            Point2::new(51.0, 0.5),
            Point2::new(0.0, 50.0),
            Point2::new(41.0, 40.0),
        ];
        let p = Params::default();
        let local = |g: usize, e: usize, x: usize| local_order(&targets[g], e, x, &p, &|| false);
        let o = target_order(base, &reps, &targets, &p, &|| false, &local);
        let mut seen = o.targets.clone();
        seen.sort();
        assert_eq!(seen, vec![(0, 0), (0, 1), (1, 0), (2, 0), (2, 1), (2, 2)]);
        // The subgroup order is the convex one: 0, 2, 1 or its reverse.
        assert!(o.subgroups == vec![0, 2, 1] || o.subgroups == vec![1, 2, 0]);
    }
}
