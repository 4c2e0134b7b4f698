//! True lower bounds on what any plan must fly, per sensor: no set of sorties from the
//! scenario's bases that observes every target with that sensor can be shorter, in the
//! scenario's plane. The report states them with the plan's gap to them.
//!
//! The relaxation ([`covering_bound`]): a sensor of reach r observes a target only from a
//! point within r of it (S-2: its range; S-1: a target abeam within the swath w is within w).
//! Contract every base that owns a reconnaissance airframe into one node 0, and weigh
//! target–target edges `max(0, d − 2r)` and base–target edges `max(0, d_nearest base − r)`.
//! The bound is the Held–Karp 1-tree bound of the multi-depot tour cover on that graph,
//! improved by subgradient steps on node penalties, and by the least number of sorties
//! endurance forces (each sortie ends with its own return edge).
//!
//! Proof that it is a lower bound. Take any sorties (closed curves from bases) of total length
//! L that see every target. Give each target t one sortie that sees it and a point p_t on that
//! sortie within r of t. A sortie visits its points p in some order; its length is at least
//! base → first p → … → last p → base (straight lines are shortest). Every such edge is at
//! least its reduced weight: |p_i p_j| ≥ |t_i t_j| − 2r and |b p_t| ≥ |b t| − r ≥ d_nearest − r
//! (triangle inequality), and lengths are ≥ 0. So L ≥ w(G), where G is the multigraph of these
//! edges on {0} ∪ targets: every target has degree 2, node 0 has degree 2k for the k sorties
//! that were given a target. For any penalties π (π_0 = 0) and w_π(i,j) = w(i,j) + π_i + π_j,
//! w(G) = w_π(G) − 2 Σ π. Drop each sortie's return edge: what is left (the sorties' paths from
//! node 0) is a spanning tree, so it weighs at least the minimum spanning tree MST_π; the k
//! dropped edges end at k distinct targets t (each sortie's last), weighing c_t = w(0,t) + π_t,
//! so they weigh at least the least sum of c_t over k or more distinct targets. And k ≥ k_min:
//! each sortie is at most the longest any airframe may fly (endurance less reserve, at cruise),
//! and they total at least the bound without k_min. Hence
//! L ≥ MST_π + R_kmin(π) − 2 Σ π for every π, and the best π found is the bound.
//! The same bound on subsets of the targets spaced a few reaches apart is a bound too (seeing
//! every target sees the subset), and often a better one on crowded targets; the largest is
//! stated ([`spaced_bound`]).
//! Tests check it against exact optima of tiny instances found by brute force.

use crate::plan::Sortie;
use crate::scenario::{Role, Scenario, SensorKind};
use crate::units::{Km, Point2};
use serde::{Deserialize, Serialize};

/// Work allowed for the subgradient steps: iterations × (targets + 1)² at most this (a dense
/// O(n²) spanning tree per step), and at most [`MAX_STEPS`] steps.
const WORK: f64 = 3e7;
const MAX_STEPS: usize = 150;

/// One sensor's lower bound and the plan's figures against it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorBound {
    pub sensor: String,
    /// The reach the relaxation gives the sensor (S-2 range, S-1 swath).
    pub reach_km: Km,
    /// No set of sorties seeing every target with this sensor flies less, in the plane.
    pub bound_km: Km,
    /// The fewest sorties endurance allows (used in the bound).
    pub sorties_at_least: usize,
    /// What the plan's sorties with this sensor fly in the plane.
    pub plan_km: Km,
}

impl SensorBound {
    /// How far the plan is above the bound, as a fraction (0.05 = 5 % above).
    pub fn gap(&self) -> f64 {
        if self.bound_km.0 > 0.0 {
            self.plan_km.0 / self.bound_km.0 - 1.0
        } else {
            0.0
        }
    }
}

/// The bound of every required sensor of `sc`, against the reconnaissance `sorties`.
pub fn sensor_bounds(sc: &Scenario, sorties: &[Sortie]) -> Vec<SensorBound> {
    // Only bases that own a reconnaissance airframe can start a sortie.
    let recon_types: Vec<&crate::scenario::AirframeType> = sc
        .airframes
        .iter()
        .filter(|a| a.role == Role::Recon)
        .collect();
    let bases: Vec<Point2> = sc
        .bases
        .iter()
        .filter(|b| recon_types.iter().any(|a| b.owns(&a.name) > 0))
        .map(|b| b.position)
        .collect();
    // The longest sortie any owned reconnaissance airframe may fly (climb and turns aside:
    // leaving them out only makes the budget larger and the bound weaker, never invalid).
    let budget = recon_types
        .iter()
        .filter(|a| sc.bases.iter().any(|b| b.owns(&a.name) > 0))
        .map(|a| (a.endurance * (1.0 - sc.options.reserve_fraction)).0 * a.speed.0)
        .fold(0.0, f64::max);
    let targets: Vec<Point2> = sc
        .groups
        .iter()
        .flat_map(|g| g.targets.iter().map(|t| t.position))
        .collect();
    if bases.is_empty() || targets.is_empty() {
        return vec![];
    }
    sc.required_sensors
        .iter()
        .filter_map(|name| sc.sensor(name))
        .map(|s| {
            let reach = match s.kind {
                SensorKind::Optical { range } => range,
                SensorKind::SideLooking { swath, .. } => swath,
            };
            let plan_km: Km = sorties
                .iter()
                .filter(|so| so.role == Role::Recon && so.sensor.as_deref() == Some(&s.name))
                .map(|so| so.length_km)
                .sum();
            // The plan is one set of such sorties: its length steers the steps (only them).
            let b = spaced_bound(
                &bases,
                &targets,
                reach,
                (budget > 0.0).then_some(Km(budget)),
                (plan_km.0 > 0.0).then_some(plan_km),
            );
            SensorBound {
                sensor: s.name.clone(),
                reach_km: reach,
                bound_km: b.km,
                sorties_at_least: b.sorties_at_least,
                plan_km,
            }
        })
        .collect()
}

/// Spacings of the target subsets tried by [`spaced_bound`], in sensor reaches.
const SPACINGS: [f64; 3] = [2.0, 4.0, 8.0];

/// The best [`covering_bound`] of all targets and of subsets spaced [`SPACINGS`] reaches
/// apart. Any sorties that see every target see every target of a subset, so each is a bound.
/// The relaxation credits a leg between two targets the full 2r, which on crowded targets
/// (discs overlapping in chains) leaves almost nothing; on a subset spaced well beyond 2r a
/// leg keeps most of its length.
pub fn spaced_bound(
    bases: &[Point2],
    targets: &[Point2],
    reach: Km,
    budget: Option<Km>,
    known: Option<Km>,
) -> Bound {
    let mut best = covering_bound(bases, targets, reach, budget, known);
    if reach.0 <= 0.0 {
        return best;
    }
    for f in SPACINGS {
        let gap = f * reach.0;
        // Greedy in the scenario's order: deterministic, and every target within `gap` of one
        // kept (so the subset still spans the targets).
        let mut kept: Vec<Point2> = Vec::new();
        for t in targets {
            if kept.iter().all(|k| k.distance(*t).0 >= gap) {
                kept.push(*t);
            }
        }
        if kept.len() == targets.len() {
            continue;
        }
        let b = covering_bound(bases, &kept, reach, budget, known);
        if b.km.0 > best.km.0 {
            best = b;
        }
    }
    best
}

/// A lower bound and the fewest sorties it assumed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    pub km: Km,
    pub sorties_at_least: usize,
}

/// A lower bound on the total length of closed tours from `bases` (each tour at most `budget`
/// long, when given) that pass within `reach` of every target; see the module doc for the
/// proof. `known`, the length of some such tours when there are any, only sizes the
/// subgradient steps: the bound holds whatever it is.
pub fn covering_bound(
    bases: &[Point2],
    targets: &[Point2],
    reach: Km,
    budget: Option<Km>,
    known: Option<Km>,
) -> Bound {
    let n = targets.len();
    if n == 0 || bases.is_empty() {
        return Bound {
            km: Km(0.0),
            sorties_at_least: 0,
        };
    }
    let r = reach.0;
    let to_base: Vec<f64> = targets
        .iter()
        .map(|t| {
            let d = bases
                .iter()
                .map(|b| b.distance(*t).0)
                .fold(f64::INFINITY, f64::min);
            (d - r).max(0.0)
        })
        .collect();
    let w = |i: usize, j: usize| (targets[i].distance(targets[j]).0 - 2.0 * r).max(0.0);
    let steps = ((WORK / ((n + 1) as f64).powi(2)) as usize).clamp(1, MAX_STEPS);
    let mut pi = vec![0.0; n];
    let mut kmin = 1usize;
    let mut best = f64::NEG_INFINITY;
    let mut lambda = 2.0;
    let mut since_best = 0;
    for step in 0..steps {
        let (value, grad) = lagrangian(&to_base, &w, &pi, kmin);
        if value > best + 1e-9 {
            best = value;
            since_best = 0;
        } else {
            since_best += 1;
            if since_best >= 8 {
                lambda *= 0.5;
                since_best = 0;
            }
        }
        if let Some(b) = budget
            && b.0 > 0.0
        {
            // Sorties total at least `best`, each at most `b`.
            let k = ((best / b.0) - 1e-9).ceil().max(1.0) as usize;
            kmin = kmin.max(k.min(n));
        }
        let norm2: f64 = grad.iter().map(|g| (g * g) as f64).sum();
        // Degree 2 everywhere: the 1-tree is a tour cover, and the bound its length (exact).
        if norm2 == 0.0 || lambda < 1e-4 || step + 1 == steps {
            break;
        }
        // Polyak's step towards a known tour length, or a little above the best bound so far.
        let target = known
            .map(|k| k.0)
            .filter(|&k| k > best)
            .unwrap_or(best.abs().max(1.0) * 1.05);
        let t = lambda * (target - value).max(1e-6 * target) / norm2;
        for (p, g) in pi.iter_mut().zip(&grad) {
            *p += t * (*g as f64);
        }
    }
    // The last k_min may have risen after the last evaluation: evaluate once more with it.
    let (value, _) = lagrangian(&to_base, &w, &pi, kmin);
    Bound {
        km: Km(best.max(value).max(0.0)),
        sorties_at_least: kmin,
    }
}

/// MST_π + R_k(π) − 2 Σ π and its subgradient (degree in the 1-tree less 2, per target).
fn lagrangian(
    to_base: &[f64],
    w: &impl Fn(usize, usize) -> f64,
    pi: &[f64],
    k: usize,
) -> (f64, Vec<i32>) {
    let n = to_base.len();
    let mut deg = vec![0i32; n];
    // Prim from node 0 (the bases); `key[j]` is target j's cheapest link into the tree.
    let mut key: Vec<f64> = (0..n).map(|j| to_base[j] + pi[j]).collect();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    let mut done = vec![false; n];
    let mut tree = 0.0;
    for _ in 0..n {
        let mut u = usize::MAX;
        let mut best = f64::INFINITY;
        for j in 0..n {
            if !done[j] && key[j] < best {
                best = key[j];
                u = j;
            }
        }
        if u == usize::MAX {
            break;
        }
        done[u] = true;
        tree += best;
        deg[u] += 1;
        if let Some(p) = parent[u] {
            deg[p] += 1;
        }
        for j in 0..n {
            if !done[j] {
                let c = w(u, j) + pi[u] + pi[j];
                if c < key[j] {
                    key[j] = c;
                    parent[j] = Some(u);
                }
            }
        }
    }
    // The return edges: the k cheapest c_t, and every further negative one.
    let mut c: Vec<(f64, usize)> = (0..n).map(|t| (to_base[t] + pi[t], t)).collect();
    c.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut ret = 0.0;
    for (i, &(ct, t)) in c.iter().enumerate() {
        if i < k || ct < 0.0 {
            ret += ct;
            deg[t] += 1;
        }
    }
    let value = tree + ret - 2.0 * pi.iter().sum::<f64>();
    (value, deg.into_iter().map(|d| d - 2).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::sensors::best_point_on_disc;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The shortest closed tour from `base` through the discs (reach r) in this order: many
    /// sweeps of the exact per-point optimum. Feasible, so at least the true optimum; the
    /// problem is convex, so the sweeps end within a hair of it.
    fn ordered_tour(base: Point2, ts: &[Point2], r: f64) -> f64 {
        let mut p: Vec<Point2> = ts.to_vec();
        for _ in 0..60 {
            for i in 0..p.len() {
                let a = if i == 0 { base } else { p[i - 1] };
                let b = if i + 1 == p.len() { base } else { p[i + 1] };
                p[i] = best_point_on_disc(a, b, ts[i], Km(r));
            }
        }
        let mut len = 0.0;
        let mut at = base;
        for q in &p {
            len += at.distance(*q).0;
            at = *q;
        }
        len + at.distance(base).0
    }

    fn permutations(items: &[usize]) -> Vec<Vec<usize>> {
        if items.len() <= 1 {
            return vec![items.to_vec()];
        }
        let mut out = vec![];
        for i in 0..items.len() {
            let mut rest = items.to_vec();
            let x = rest.remove(i);
            for mut p in permutations(&rest) {
                p.insert(0, x);
                out.push(p);
            }
        }
        out
    }

    /// The best single tour over `set` from any base (brute force over orders).
    fn best_tour(bases: &[Point2], ts: &[Point2], set: &[usize], r: f64) -> f64 {
        let mut best = f64::INFINITY;
        for perm in permutations(set) {
            let pts: Vec<Point2> = perm.iter().map(|&i| ts[i]).collect();
            for &b in bases {
                best = best.min(ordered_tour(b, &pts, r));
            }
        }
        best
    }

    /// The exact optimum of the tour cover: every partition of the targets into tours (each
    /// within `budget`), each tour the best order from the best base.
    fn brute_force(bases: &[Point2], ts: &[Point2], r: f64, budget: f64) -> f64 {
        let n = ts.len();
        let mut tour = std::collections::HashMap::new();
        for mask in 1u32..(1 << n) {
            let set: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
            let l = best_tour(bases, ts, &set, r);
            tour.insert(mask, if l <= budget { l } else { f64::INFINITY });
        }
        // Cheapest cover of `mask` by disjoint tours (a target seen twice never helps).
        let full = (1u32 << n) - 1;
        let mut best = vec![f64::INFINITY; 1 << n];
        best[0] = 0.0;
        for mask in 1..=full {
            let low = mask & mask.wrapping_neg();
            let mut sub = mask;
            while sub > 0 {
                if sub & low != 0 {
                    let v = best[(mask & !sub) as usize] + tour[&sub];
                    if v < best[mask as usize] {
                        best[mask as usize] = v;
                    }
                }
                sub = (sub - 1) & mask;
            }
        }
        best[full as usize]
    }

    #[test]
    fn one_target_is_exact() {
        let b = covering_bound(
            &[Point2::new(0.0, 0.0), Point2::new(100.0, 0.0)],
            &[Point2::new(0.0, 50.0)],
            Km(7.5),
            None,
            None,
        );
        // Out to the disc and back from the nearer base: 2 × (50 − 7.5).
        assert!((b.km.0 - 85.0).abs() < 1e-9, "{b:?}");
    }

    #[test]
    fn points_on_a_line_stay_under_out_and_back() {
        // Targets on a ray from the base: the optimum is out to the last disc and back, 236 km.
        // The relaxation credits 2r between each pair of neighbours, so its best is the cover
        // 0 → t1 → … → t6 → 0 of 18 + 5 × 16 + 118 = 216 km.
        let ts: Vec<Point2> = (1..=6).map(|i| Point2::new(0.0, 20.0 * i as f64)).collect();
        let b = covering_bound(
            &[Point2::new(0.0, 0.0)],
            &ts,
            Km(2.0),
            None,
            Some(Km(236.0)),
        );
        assert!(b.km.0 <= 216.0 + 1e-6 && b.km.0 > 200.0, "{b:?}");
    }

    #[test]
    fn never_above_the_brute_force_optimum_of_tiny_instances() {
        let mut seed = 7u64;
        let mut tight = 0;
        for case in 0..24 {
            let nb = 1 + case % 2;
            let n = 3 + case % 3;
            let bases: Vec<Point2> = (0..nb)
                .map(|_| Point2::new(100.0 * lcg(&mut seed), 100.0 * lcg(&mut seed)))
                .collect();
            let ts: Vec<Point2> = (0..n)
                .map(|_| Point2::new(100.0 * lcg(&mut seed), 100.0 * lcg(&mut seed)))
                .collect();
            let r = [0.0, 2.0, 7.5, 15.0][case % 4];
            // Every third case with a budget that forces more than one tour.
            let unlimited = brute_force(&bases, &ts, r, f64::INFINITY);
            let budget = if case % 3 == 2 {
                0.6 * unlimited
            } else {
                f64::INFINITY
            };
            let opt = brute_force(&bases, &ts, r, budget);
            if !opt.is_finite() {
                continue;
            }
            // Steered by the optimum on odd cases, by nothing on even ones.
            let known = (case % 2 == 1).then_some(Km(opt));
            let b = covering_bound(
                &bases,
                &ts,
                Km(r),
                budget.is_finite().then_some(Km(budget)),
                known,
            );
            assert!(
                b.km.0 <= opt + 1e-6,
                "case {case}: bound {} over the optimum {opt}",
                b.km.0
            );
            // A bound that cannot fail would be useless: it is mostly close.
            if b.km.0 >= 0.9 * opt {
                tight += 1;
            }
            // Points (no reach): the 1-tree bound of a tiny tour is all but exact.
            if r == 0.0 && budget.is_infinite() {
                assert!(
                    b.km.0 >= 0.98 * opt,
                    "case {case}: bound {} of {opt}",
                    b.km.0
                );
            }
        }
        assert!(tight >= 9, "only {tight} bounds within 10 % of the optimum");
    }

    #[test]
    fn spaced_subsets_tighten_crowded_targets() {
        // 101 targets 1 km apart on a line 50 km north of the base: every leg between
        // neighbours is credited to nothing, yet a tour must run the line's length less 2r.
        let ts: Vec<Point2> = (0..=100).map(|i| Point2::new(i as f64, 50.0)).collect();
        let base = [Point2::new(0.0, 0.0)];
        let all = covering_bound(&base, &ts, Km(7.5), None, None);
        let spaced = spaced_bound(&base, &ts, Km(7.5), None, None);
        // A feasible tour: up to (0, 42.5), along to (100, 42.5), straight back.
        let feasible = 42.5 + 100.0 + (100.0_f64.powi(2) + 42.5_f64.powi(2)).sqrt();
        assert!(spaced.km.0 <= feasible, "{spaced:?} over {feasible}");
        assert!(spaced.km.0 > all.km.0 + 50.0, "{spaced:?} against {all:?}");
    }

    #[test]
    fn centre_distances_would_overstate_it() {
        // The reach matters: ignoring it (a tour through the centres) exceeds the optimum.
        let ts = [Point2::new(0.0, 30.0), Point2::new(10.0, 40.0)];
        let bases = [Point2::new(0.0, 0.0)];
        let opt = brute_force(&bases, &ts, 7.5, f64::INFINITY);
        let centres = covering_bound(&bases, &ts, Km(0.0), None, None);
        let reached = covering_bound(&bases, &ts, Km(7.5), None, None);
        assert!(centres.km.0 > opt + 1.0);
        assert!(reached.km.0 <= opt + 1e-6);
    }
}
