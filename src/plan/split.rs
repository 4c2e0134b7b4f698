//! Sorties chosen by cost: after level 1's single linkage, a local search over which target
//! subgroups each sortie of one sensor flies, priced by what the sortie costs to fly from its
//! best base under the real constraints (the usable endurance with the flown allowance,
//! [`Ctx::needed`] / [`Ctx::usable`]; every base with reconnaissance airframes among the
//! [`super::MAX_BASES`] nearest).
//!
//! Single linkage groups by gaps between targets and never by where the bases are or how full
//! a sortie is: it leaves lone subgroups as sorties of their own and sorties that end far from
//! home. The moves are a routing local search's, on whole subgroups: merge two sorties,
//! relocate a subgroup to a nearby sortie, exchange two subgroups between sorties, split a
//! sortie's route into two where two sorties (from their own best bases) fly less. A move is
//! taken only when it lowers the objective's sum (flight time then exposure, or exposure then
//! flight time) and every sortie it makes fits endurance. Route order inside a sortie stays the
//! route engine's (levels 2–4); the moves are tried in a fixed order with seeded routes, so the
//! same seed gives the same split.
//!
//! Capacity and turnaround never make a split infeasible (a sortie waits for an airframe) and
//! level 3 places the sorties afterwards; the caller keeps the single-linkage plan instead
//! whenever it scores better on the objective (the makespan objective in particular, where
//! fewer, longer sorties can land later).

use super::{Ctx, LocalCache, Objective, aco, exposure};
use crate::units::{Hours, Km, Point2};
use rayon::prelude::*;
use std::collections::HashMap;

/// How many of a subgroup's nearest subgroups name the sorties it may move to.
const NEAR: usize = 6;

/// How many of the bases nearest a sortie price it; the chosen split's sorties are then
/// planned from all of [`super::MAX_BASES`].
const PRICE_BASES: usize = 2;

/// Passes over all moves; the search stops earlier when a pass finds nothing.
const PASSES: usize = 4;

/// Slack of the subgroup-level estimate before a move is priced ([`worth`]).
const SLACK: f64 = 0.5;
const SLACK_KM: f64 = 1.0;

/// How many of a sortie's cuts (the best by the subgroup-level estimate) are priced.
const SPLITS_PRICED: usize = 2;

/// Moves must save at least this much (hours), so rounding never cycles.
const EPS: f64 = 1e-9;

/// What a sortie over a set of subgroups costs, as the objective counts it.
#[derive(Clone, Debug)]
struct Price {
    /// (primary, secondary): (time, exposure) or (exposure, time), hours.
    key: (f64, f64),
    /// The subgroups in the order the best base's route visits them.
    order: Vec<usize>,
    /// Flight time of the chosen option, hours, and its base (scenario index).
    time: f64,
    base: usize,
}

/// The sorties' prices, computed once per set of subgroups.
struct Pricer<'c, 'a> {
    ctx: &'c Ctx<'a>,
    params: aco::Params,
    local: LocalCache,
    known: HashMap<Vec<usize>, Option<Price>>,
    stop: &'c (dyn Fn() -> bool + Sync),
    /// The fastest reconnaissance cruise speed, km/h.
    fastest: f64,
    /// The longest planned time any reconnaissance airframe may fly within endurance, hours.
    longest: f64,
}

impl Pricer<'_, '_> {
    /// The best feasible way to fly `members` (sorted) from any candidate base, or None: by a
    /// quick pricing (the nearest [`PRICE_BASES`], a short colony, the reorder pass from the
    /// engine's order), or, when `thorough`, as the plan itself flies a sortie (every
    /// candidate base, the full colony and both starts of the reorder pass).
    fn price_with(&self, members: &[usize], thorough: bool) -> Option<Price> {
        if members.is_empty() {
            return Some(Price {
                key: (0.0, 0.0),
                order: vec![],
                time: 0.0,
                base: usize::MAX,
            });
        }
        let ctx = self.ctx;
        let params = if thorough { &ctx.params } else { &self.params };
        let local = ctx.local_solver(params, &self.local, self.stop);
        let want_exposure = ctx.objective == Objective::Exposure;
        let radars: Vec<crate::scenario::Radar> =
            ctx.sc.groups.iter().map(|g| g.radar.clone()).collect();
        let mut best: Option<Price> = None;
        let bases = if thorough { usize::MAX } else { PRICE_BASES };
        for b in ctx.candidate_bases(members).into_iter().take(bases) {
            let order = ctx.cluster_order(b, members, params, &local, self.stop);
            // Quick pricing reorders from the engine's order alone: the colony's tour through
            // all the targets, the second start, is kept for the split chosen (on 1 000
            // targets pricing every move with it took 3× the plan's time for 1 % fewer km).
            let routes = ctx.sensor_routes(
                ctx.sc.bases[b].position,
                &order,
                params,
                self.stop,
                thorough,
            );
            let Some(route) = routes.first() else {
                continue;
            };
            let length = exposure::path_length(&route.path);
            let inside = if want_exposure {
                exposure::inside_length(&route.path, &radars)
            } else {
                Km(0.0)
            };
            for &(_, t) in ctx.recon.iter().filter(|r| r.0 == b) {
                let a = &ctx.sc.airframes[t];
                let time = length / a.speed;
                if ctx.needed(t, time).0 > ctx.usable(t).0 {
                    continue;
                }
                let ex = (inside / a.speed).0;
                let key = if want_exposure {
                    (ex, time.0)
                } else {
                    (time.0, ex)
                };
                if best.as_ref().is_none_or(|p| less(key, p.key)) {
                    best = Some(Price {
                        key,
                        order: order.subgroups.clone(),
                        time: time.0,
                        base: b,
                    });
                }
            }
        }
        best
    }

    /// Price every set not priced yet, in parallel (each price depends on its set only).
    fn price(&mut self, sets: &[Vec<usize>]) {
        self.price_sets(sets, false);
    }

    /// Price again, as the plan flies them, the sets the quick pricing found unflyable.
    fn reprice_unfit(&mut self, sets: &[Vec<usize>]) {
        self.price_sets(sets, true);
    }

    fn price_sets(&mut self, sets: &[Vec<usize>], thorough: bool) {
        let mut todo: Vec<&Vec<usize>> = sets
            .iter()
            .filter(|s| match self.known.get(*s) {
                None => true,
                Some(price) => thorough && price.is_none(),
            })
            .collect();
        todo.sort();
        todo.dedup();
        let this = &*self;
        let fresh: Vec<(Vec<usize>, Option<Price>)> = todo
            .par_iter()
            .map(|s| ((*s).clone(), this.price_with(s, thorough)))
            .collect();
        self.known.extend(fresh);
    }

    fn get(&self, set: &[usize]) -> Option<&Price> {
        self.known.get(set).and_then(|p| p.as_ref())
    }

    /// The priced sortie's route at the level of subgroups: its base, then the centroids of
    /// its subgroups in visiting order (closed back to the base).
    fn tour(&self, set: &[usize]) -> Option<Vec<Point2>> {
        let p = self.get(set)?;
        if p.base == usize::MAX {
            return None;
        }
        let mut tour = vec![self.ctx.sc.bases[p.base].position];
        tour.extend(p.order.iter().map(|&h| self.ctx.reps[h]));
        Some(tour)
    }

    /// What leaving subgroup `g` out of the priced sortie `set` saves on its subgroup-level
    /// route, km (the whole route when g is alone in it).
    fn removal(&self, set: &[usize], g: usize) -> f64 {
        let (Some(tour), Some(p)) = (self.tour(set), self.get(set)) else {
            return 0.0;
        };
        let Some(i) = p.order.iter().position(|&h| h == g).map(|i| i + 1) else {
            return 0.0;
        };
        let m = tour.len();
        let (a, q, b) = (tour[i - 1], tour[i], tour[(i + 1) % m]);
        a.distance(q).0 + q.distance(b).0 - a.distance(b).0
    }

    /// The cheapest detour that takes the priced sortie `set` to subgroup `g`'s centroid, km.
    fn insertion(&self, set: &[usize], g: usize) -> f64 {
        let Some(tour) = self.tour(set) else {
            return 0.0;
        };
        let q = self.ctx.reps[g];
        (0..tour.len())
            .map(|i| {
                let (a, b) = (tour[i], tour[(i + 1) % tour.len()]);
                a.distance(q).0 + q.distance(b).0 - a.distance(b).0
            })
            .fold(f64::INFINITY, f64::min)
            .max(0.0)
    }

    /// Whether adding the subgroups `extra` to the priced sortie `set` surely breaks endurance:
    /// its route then at least detours to the farthest of their centroids (cheapest insertion
    /// between the sortie's subgroup points), and even at the fastest airframe's speed that is
    /// over the longest time any airframe may fly. A filter before the real price, which alone
    /// decides a move: it errs towards pricing.
    fn surely_too_long(&self, set: &[usize], extra: &[usize]) -> bool {
        let Some(p) = self.get(set) else {
            return true;
        };
        // The largest single detour, not their sum: points of `extra` may share one.
        let added = extra
            .iter()
            .map(|&g| self.insertion(set, g))
            .fold(0.0, f64::max);
        p.time + added / self.fastest > self.longest + EPS
    }
}

/// The detour (km) a move may add on the subgroup-level routes, against what it saves there,
/// and still be priced: those routes leave out the targets, so they only sort out the moves
/// that cannot pay.
fn worth(saved: f64) -> f64 {
    saved * (1.0 + SLACK) + SLACK_KM
}

/// The length of the closed tour through `points`, km.
fn closed(points: &[Point2]) -> f64 {
    let m = points.len();
    (0..m)
        .map(|i| points[i].distance(points[(i + 1) % m]).0)
        .sum()
}

fn less(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 < b.0 - EPS || ((a.0 - b.0).abs() <= EPS && a.1 < b.1 - EPS)
}

/// Of the candidate moves `(k, cost before, cost after)`, the one that saves most, among those
/// that save at all (the first of equals).
fn best_saving(moves: impl Iterator<Item = (usize, (f64, f64), (f64, f64))>) -> Option<usize> {
    let mut best: Option<((f64, f64), usize)> = None;
    for (k, old, new) in moves {
        if less(new, old) {
            let d = (new.0 - old.0, new.1 - old.1);
            if best.is_none_or(|(bd, _)| less(d, bd)) {
                best = Some((d, k));
            }
        }
    }
    best.map(|(_, k)| k)
}

/// `set` with `out` replaced by `put`, sorted.
fn swapped(set: &[usize], out: usize, put: usize) -> Vec<usize> {
    sorted(
        set.iter()
            .copied()
            .filter(|&x| x != out)
            .chain([put])
            .collect(),
    )
}

fn add(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 + b.0, a.1 + b.1)
}

fn sorted(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v
}

/// What the search did, for the report.
pub(crate) struct Outcome {
    pub clusters: Vec<Vec<usize>>,
    pub moves: usize,
}

/// Improve `start` (the single-linkage split of one sensor's sorties; `ctx` has that one
/// sensor). Returns the improved clusters, each sorted, ordered by first subgroup.
pub(crate) fn improve(
    ctx: &Ctx,
    start: &[Vec<usize>],
    params: &aco::Params,
    stop: &(dyn Fn() -> bool + Sync),
) -> Outcome {
    let n = ctx.groups.len();
    let mut pricer = Pricer {
        ctx,
        params: params.clone(),
        local: LocalCache::default(),
        known: HashMap::new(),
        stop,
        fastest: ctx
            .recon
            .iter()
            .map(|&(_, t)| ctx.sc.airframes[t].speed.0)
            .fold(0.0, f64::max),
        longest: ctx
            .recon
            .iter()
            .map(|&(_, t)| {
                // needed(t, x) is affine in x: solve needed = usable.
                let at0 = ctx.needed(t, Hours(0.0)).0;
                let at1 = ctx.needed(t, Hours(1.0)).0;
                (ctx.usable(t).0 - at0) / (at1 - at0)
            })
            .fold(0.0, f64::max),
    };
    let mut clusters: Vec<Vec<usize>> = start.iter().cloned().map(sorted).collect();
    pricer.price(&clusters);
    // The start's sorties fit as the plan flew them; the quick pricing (two bases, a short
    // colony) may find a tight one over endurance, and is then given the plan's own (on 5 000
    // targets one such S-1 sortie kept all 132 single-linkage sorties from being improved).
    pricer.reprice_unfit(&clusters);
    if clusters.iter().any(|c| pricer.get(c).is_none()) {
        // Only feasible splits are improved (the caller's start always is).
        return Outcome { clusters, moves: 0 };
    }
    // A subgroup's neighbours: the nearest subgroups by their closest targets' centroids.
    let near: Vec<Vec<usize>> = (0..n)
        .map(|g| {
            let mut others: Vec<(f64, usize)> = (0..n)
                .filter(|&h| h != g)
                .map(|h| (ctx.reps[g].distance(ctx.reps[h]).0, h))
                .collect();
            let k = NEAR.min(others.len());
            if k > 0 && k < others.len() {
                others
                    .select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            }
            others.truncate(k);
            others.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            others.into_iter().map(|(_, h)| h).collect()
        })
        .collect();
    let mut moves = 0;
    for _ in 0..PASSES {
        if stop() {
            break;
        }
        let before = moves;
        moves += merge_pass(&mut clusters, &mut pricer, &near, n);
        moves += relocate_pass(&mut clusters, &mut pricer, &near, n);
        moves += exchange_pass(&mut clusters, &mut pricer, &near, n);
        moves += split_pass(&mut clusters, &mut pricer);
        if moves == before {
            break;
        }
    }
    clusters.retain(|c| !c.is_empty());
    clusters.sort();
    Outcome { clusters, moves }
}

/// Which cluster each subgroup is in.
fn owner(clusters: &[Vec<usize>], n: usize) -> Vec<usize> {
    let mut o = vec![usize::MAX; n];
    for (ci, c) in clusters.iter().enumerate() {
        for &g in c {
            o[g] = ci;
        }
    }
    o
}

/// The clusters near cluster `ci` (holding a neighbour of one of its subgroups), ascending.
fn near_clusters(
    clusters: &[Vec<usize>],
    own: &[usize],
    near: &[Vec<usize>],
    members: &[usize],
    ci: usize,
) -> Vec<usize> {
    let mut out: Vec<usize> = members
        .iter()
        .flat_map(|&g| near[g].iter().map(|&h| own[h]))
        .filter(|&c| c != ci && c != usize::MAX && !clusters[c].is_empty())
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Merge pairs of nearby sorties into one where that flies less: best saving first, each
/// sortie in at most one merge per pass.
fn merge_pass(
    clusters: &mut [Vec<usize>],
    pricer: &mut Pricer,
    near: &[Vec<usize>],
    n: usize,
) -> usize {
    let own = owner(clusters, n);
    let mut pairs = Vec::new();
    for (a, ca) in clusters.iter().enumerate() {
        for b in near_clusters(clusters, &own, near, ca, a) {
            if a < b && !pricer.surely_too_long(ca, &clusters[b]) {
                pairs.push((a, b, sorted([ca.clone(), clusters[b].clone()].concat())));
            }
        }
    }
    let sets: Vec<Vec<usize>> = pairs.iter().map(|p| p.2.clone()).collect();
    pricer.price(&sets);
    let mut gains: Vec<(f64, f64, usize, usize, Vec<usize>)> = Vec::new();
    for (a, b, u) in pairs {
        let (Some(pu), Some(pa), Some(pb)) = (
            pricer.get(&u),
            pricer.get(&clusters[a]),
            pricer.get(&clusters[b]),
        ) else {
            continue;
        };
        let old = add(pa.key, pb.key);
        if less(pu.key, old) {
            gains.push((pu.key.0 - old.0, pu.key.1 - old.1, a, b, u));
        }
    }
    gains.sort_by(|x, y| {
        x.0.total_cmp(&y.0)
            .then(x.1.total_cmp(&y.1))
            .then((x.2, x.3).cmp(&(y.2, y.3)))
    });
    let mut used = vec![false; clusters.len()];
    let mut done = 0;
    for (_, _, a, b, u) in gains {
        if used[a] || used[b] {
            continue;
        }
        used[a] = true;
        used[b] = true;
        clusters[a] = u;
        clusters[b].clear();
        done += 1;
    }
    done
}

/// Move single subgroups to a nearby sortie (or out of a sortie it is alone in) where the two
/// sorties together fly less; subgroups in index order, the best move for each.
fn relocate_pass(
    clusters: &mut [Vec<usize>],
    pricer: &mut Pricer,
    near: &[Vec<usize>],
    n: usize,
) -> usize {
    let mut done = 0;
    for g in 0..n {
        let own = owner(clusters, n);
        let a = own[g];
        if a == usize::MAX {
            continue;
        }
        let mut targets: Vec<usize> = near[g]
            .iter()
            .map(|&h| own[h])
            .filter(|&c| c != a && c != usize::MAX)
            .collect();
        targets.sort_unstable();
        targets.dedup();
        // Only moves that look worth it on the subgroup-level routes are priced.
        let saved = pricer.removal(&clusters[a], g);
        targets.retain(|&b| {
            !pricer.surely_too_long(&clusters[b], &[g])
                && pricer.insertion(&clusters[b], g) <= worth(saved)
        });
        if targets.is_empty() {
            continue;
        }
        let rest: Vec<usize> = clusters[a].iter().copied().filter(|&x| x != g).collect();
        let grown: Vec<Vec<usize>> = targets
            .iter()
            .map(|&b| sorted([clusters[b].clone(), vec![g]].concat()))
            .collect();
        let mut sets = grown.clone();
        sets.push(rest.clone());
        pricer.price(&sets);
        let (Some(pa), Some(pr)) = (pricer.get(&clusters[a]), pricer.get(&rest)) else {
            continue;
        };
        let (pa, pr) = (pa.key, pr.key);
        let best = best_saving(targets.iter().enumerate().filter_map(|(k, &b)| {
            let (pb, pg) = (pricer.get(&clusters[b])?, pricer.get(&grown[k])?);
            Some((k, add(pa, pb.key), add(pr, pg.key)))
        }));
        if let Some(k) = best {
            let b = targets[k];
            clusters[a] = rest;
            clusters[b] = grown[k].clone();
            done += 1;
        }
    }
    done
}

/// Exchange a subgroup with one of its neighbours in another sortie where the two sorties
/// together fly less.
fn exchange_pass(
    clusters: &mut [Vec<usize>],
    pricer: &mut Pricer,
    near: &[Vec<usize>],
    n: usize,
) -> usize {
    let mut done = 0;
    for g in 0..n {
        let own = owner(clusters, n);
        let a = own[g];
        if a == usize::MAX {
            continue;
        }
        let mut pairs: Vec<(usize, usize, Vec<usize>, Vec<usize>)> = near[g]
            .iter()
            .filter(|&&h| own[h] != a && own[h] != usize::MAX)
            .filter(|&&h| {
                // Worth pricing on the subgroup-level routes?
                let b = own[h];
                let saved = pricer.removal(&clusters[a], g) + pricer.removal(&clusters[b], h);
                let added = pricer.insertion(&clusters[a], h) + pricer.insertion(&clusters[b], g);
                added <= worth(saved)
            })
            .map(|&h| {
                let b = own[h];
                (
                    h,
                    b,
                    swapped(&clusters[a], g, h),
                    swapped(&clusters[b], h, g),
                )
            })
            .collect();
        if pairs.is_empty() {
            continue;
        }
        let sets: Vec<Vec<usize>> = pairs
            .iter()
            .flat_map(|p| [p.2.clone(), p.3.clone()])
            .collect();
        pricer.price(&sets);
        let Some(pa) = pricer.get(&clusters[a]).map(|p| p.key) else {
            continue;
        };
        let best = best_saving(pairs.iter().enumerate().filter_map(|(k, (_, b, na, nb))| {
            let (pb, pna, pnb) = (pricer.get(&clusters[*b])?, pricer.get(na)?, pricer.get(nb)?);
            Some((k, add(pa, pb.key), add(pna.key, pnb.key)))
        }));
        if let Some(k) = best {
            let (_, b, na, nb) = pairs.swap_remove(k);
            clusters[a] = na;
            clusters[b] = nb;
            done += 1;
        }
    }
    done
}

/// Split a sortie's route into two contiguous stretches, each flown from its own best base,
/// where that flies less than the one sortie.
fn split_pass(clusters: &mut Vec<Vec<usize>>, pricer: &mut Pricer) -> usize {
    let mut done = 0;
    let count = clusters.len();
    for ci in 0..count {
        let Some(p) = pricer.get(&clusters[ci]) else {
            continue;
        };
        let (key, order) = (p.key, p.order.clone());
        if order.len() < 2 {
            continue;
        }
        // Each cut estimated on subgroup-level routes, each part from its best base; only the
        // few best cuts that might pay are priced.
        let whole = pricer.tour(&clusters[ci]).map_or(0.0, |t| closed(&t));
        let bases: Vec<Point2> = {
            let mut b: Vec<usize> = pricer.ctx.recon.iter().map(|r| r.0).collect();
            b.dedup();
            b.iter().map(|&b| pricer.ctx.sc.bases[b].position).collect()
        };
        let from_best = |part: &[usize]| {
            bases
                .iter()
                .map(|&b| {
                    let mut t = vec![b];
                    t.extend(part.iter().map(|&h| pricer.ctx.reps[h]));
                    closed(&t)
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut estimated: Vec<(f64, usize)> = (1..order.len())
            .map(|i| (from_best(&order[..i]) + from_best(&order[i..]), i))
            .filter(|&(e, _)| e <= worth(whole) - SLACK * whole)
            .collect();
        estimated.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        estimated.truncate(SPLITS_PRICED);
        let cuts: Vec<(Vec<usize>, Vec<usize>)> = estimated
            .iter()
            .map(|&(_, i)| (sorted(order[..i].to_vec()), sorted(order[i..].to_vec())))
            .collect();
        if cuts.is_empty() {
            continue;
        }
        let sets: Vec<Vec<usize>> = cuts
            .iter()
            .flat_map(|c| [c.0.clone(), c.1.clone()])
            .collect();
        pricer.price(&sets);
        let best = best_saving(cuts.iter().enumerate().filter_map(|(k, (x, y))| {
            let (px, py) = (pricer.get(x)?, pricer.get(y)?);
            Some((k, key, add(px.key, py.key)))
        }));
        if let Some(k) = best {
            let (x, y) = cuts[k].clone();
            clusters[ci] = x;
            clusters.push(y);
            done += 1;
        }
    }
    done
}
