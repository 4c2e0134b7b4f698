//! The colony's loop (Algorithm 2): build, improve, record the best, update the trails, stop
//! at the iteration limit, at the caller's stop, or when the colony has degenerated.

use super::candidates::Candidates;
use super::construct::{self, Scratch, Shared};
use super::local_search::{self, LocalSearch, Queue, Tour};
use super::pheromone::Pheromone;
use super::{
    Budget, Construction, Costs, Params, Shape, Solution, StopReason, Variant, fuzzy, rng,
};
use rayon::prelude::*;

/// Per-thread state: scratch for the walk and the local search.
struct Worker {
    scratch: Scratch,
    order: Vec<u32>,
    tour: Tour,
    queue: Queue,
}

impl Worker {
    fn new(n: usize) -> Self {
        Worker {
            scratch: Scratch::new(n),
            order: Vec::with_capacity(n),
            tour: Tour::new(n),
            queue: Queue::new(n),
        }
    }
}

struct Ant {
    order: Vec<u32>,
    cost: f64,
}

fn closed_cost(costs: &dyn Costs, order: &[u32]) -> f64 {
    let n = order.len();
    (0..n)
        .map(|i| costs.cost(order[i] as usize, order[(i + 1) % n] as usize))
        .sum()
}

/// A nearest-neighbour tour from the path's start (or node 0), closed by the path's end.
fn nearest_neighbour(costs: &dyn Costs, ends: Option<(u32, u32)>) -> Vec<u32> {
    let n = costs.len();
    let mut used = vec![false; n];
    let first = ends.map_or(0, |(s, _)| s);
    let mut order = vec![first];
    used[first as usize] = true;
    if let Some((_, e)) = ends {
        used[e as usize] = true;
    }
    let free = n - usize::from(ends.is_some());
    while order.len() < free {
        let cur = order[order.len() - 1] as usize;
        let mut best = (f64::INFINITY, usize::MAX);
        for (j, &u) in used.iter().enumerate() {
            if !u {
                let c = costs.cost(cur, j);
                if c < best.0 || best.1 == usize::MAX {
                    best = (c, j);
                }
            }
        }
        used[best.1] = true;
        order.push(best.1 as u32);
    }
    if let Some((_, e)) = ends {
        order.push(e);
    }
    order
}

/// The order the caller wants: a closed tour from node 0, or start … end.
fn to_shape(order: &[u32], shape: Shape) -> Vec<usize> {
    let n = order.len();
    let at = |i: usize| order[i % n] as usize;
    match shape {
        Shape::Closed => {
            let p = order.iter().position(|&v| v == 0).unwrap_or(0);
            (0..n).map(|i| at(p + i)).collect()
        }
        Shape::Path { start, end } => {
            let p = order.iter().position(|&v| v as usize == start).unwrap_or(0);
            if at(p + n - 1) == end {
                (0..n).map(|i| at(p + i)).collect()
            } else {
                // The tour runs start ← … ← end: read it backwards.
                (0..n).map(|i| at(p + n - i)).collect()
            }
        }
    }
}

/// Iterations without progress after which MMAS trails are reset to τ_max.
const STAGNATION: usize = 50;

/// The fewest iterations without a better tour that end a colony of few nodes early (see
/// [`Params::stall_limit`]).
const STALL_AT_LEAST: usize = 5;

pub fn run(costs: &dyn Costs, shape: Shape, params: &Params, budget: &dyn Budget) -> Solution {
    let n = costs.len();
    let symmetric = costs.is_symmetric();
    let ends = match shape {
        Shape::Closed => None,
        Shape::Path { start, end } => Some((start as u32, end as u32)),
    };
    let fixed = ends.map(|(s, e)| (e, s));
    let cand = Candidates::build(costs, params.candidates.max(5));
    // The scale of a typical short edge, for rounding guards.
    let short: f64 = (0..n)
        .map(|i| costs.cost(i, cand.of(i)[0] as usize))
        .sum::<f64>()
        / n as f64;
    let eps = 1e-9 * short.max(1e-12);
    let ls = (params.local_search && symmetric).then(|| LocalSearch::new(costs, &cand, fixed, eps));

    let mut best = Tour::new(n);
    best.set(&nearest_neighbour(costs, ends));
    if let Some(ls) = &ls {
        let mut q = Queue::new(n);
        for &v in &best.order {
            q.push(v);
        }
        ls.run(&mut best, &mut q);
    }
    let mut best_cost = closed_cost(costs, &best.order);
    budget.improved(best_cost);

    let dense = params.construction == Construction::Paper;
    let k = cand.k();
    let inv = |d: f64| 1.0 / d.max(eps);
    let eta_beta: Vec<f64> = if dense {
        (0..n * n)
            .map(|x| inv(costs.cost(x / n, x % n)).powf(params.beta))
            .collect()
    } else {
        (0..n * k)
            .map(|x| inv(costs.cost(x / k, cand.of(x / k)[x % k] as usize)).powf(params.beta))
            .collect()
    };
    let rho = params.rho.clamp(0.0, 1.0);
    let bounds_for = |len: f64| {
        let max = 1.0 / ((1.0 - rho).max(1e-6) * len);
        // MMAS's τ_min: the colony rebuilds the best tour with probability p_best once
        // converged, choosing among about k/2 options per step.
        let root = params.p_best.clamp(1e-6, 0.999).powf(1.0 / n as f64);
        let avg = (k as f64 / 2.0).max(2.0);
        let min = max * (1.0 - root) / ((avg - 1.0) * root);
        (min.min(max), max)
    };
    let mut pher = Pheromone::new(n, (!dense).then_some(&cand), 0.0);
    let reset = |pher: &mut Pheromone, len: f64| {
        if params.variant.bounded() {
            let (lo, hi) = bounds_for(len);
            pher.reset(hi);
            pher.set_bounds(lo, hi);
        } else {
            pher.reset(params.ants as f64 / len);
        }
    };
    reset(&mut pher, best_cost);

    // Threads pay off only when an iteration has real work; small solves stay on this one.
    let parallel = params.threads > 1 && n * params.ants >= 2000;
    let pool = if parallel {
        rayon::ThreadPoolBuilder::new()
            .num_threads(params.threads)
            .build()
            .ok()
    } else {
        None
    };
    let stall_limit = params
        .stall_limit
        .map(|l| l.min((n / 2).max(STALL_AT_LEAST)));
    let mut choice = vec![0.0; if dense { 0 } else { n * k }];
    let mut iteration = 0usize;
    let mut stall = 0usize;
    let reason = loop {
        if iteration >= params.iterations {
            break StopReason::IterationLimit;
        }
        if budget.stop() {
            break StopReason::Stopped;
        }
        if !dense {
            for i in 0..n {
                for s in 0..k {
                    let t = pher.at(i, s);
                    let t = if params.alpha == 1.0 {
                        t
                    } else {
                        t.powf(params.alpha)
                    };
                    choice[i * k + s] = t * eta_beta[i * k + s];
                }
            }
        }
        let shared = Shared {
            costs,
            cand: &cand,
            pher: &pher,
            alpha: params.alpha,
            eta_beta_all: dense.then_some(&eta_beta[..]),
            choice: &choice,
            ends,
            source: match params.construction {
                Construction::Focused { new_edges } => Some((&best, new_edges.max(1))),
                _ => None,
            },
            symmetric,
        };
        let one_ant = |w: &mut Worker, a: usize| -> Ant {
            let mut r = rng::stream(params.seed, iteration as u64, a as u64);
            construct::build(&shared, &mut r, &mut w.scratch, &mut w.order);
            if let Some(ls) = &ls {
                w.tour.set(&w.order);
                match shared.source {
                    Some((src, _)) => {
                        // Only around the edges the ant changed.
                        for &v in &w.tour.order {
                            let s = w.tour.succ(v);
                            if s != src.succ(v) && s != src.pred(v) {
                                w.queue.push(v);
                                w.queue.push(s);
                            }
                        }
                    }
                    None => w.tour.order.iter().for_each(|&v| w.queue.push(v)),
                }
                ls.run(&mut w.tour, &mut w.queue);
                w.order.clear();
                w.order.extend_from_slice(&w.tour.order);
            }
            Ant {
                cost: closed_cost(costs, &w.order),
                order: w.order.clone(),
            }
        };
        let mut ants: Vec<Ant> = match &pool {
            Some(pool) => pool.install(|| {
                (0..params.ants)
                    .into_par_iter()
                    .map_init(|| Worker::new(n), one_ant)
                    .collect()
            }),
            _ => {
                let mut w = Worker::new(n);
                (0..params.ants).map(|a| one_ant(&mut w, a)).collect()
            }
        };
        iteration += 1;

        let (mut ib, mut worst) = (0, ants[0].cost);
        for (a, ant) in ants.iter().enumerate() {
            if ant.cost < ants[ib].cost {
                ib = a;
            }
            worst = worst.max(ant.cost);
        }
        if params.local_search && !symmetric {
            // Asymmetric costs: the reversing moves do not apply; improve the iteration's best
            // with direction-keeping Or-opt instead.
            let ant = &mut ants[ib];
            local_search::directed_or_opt(costs, &mut ant.order, ends.is_some(), eps);
            ant.cost = closed_cost(costs, &ant.order);
        }
        let ib_cost = ants[ib].cost;
        if ib_cost < best_cost - eps {
            best.set(&ants[ib].order);
            best_cost = ib_cost;
            budget.improved(best_cost);
            stall = 0;
            if params.variant.bounded() {
                let (lo, hi) = bounds_for(best_cost);
                pher.set_bounds(lo, hi);
            }
        } else {
            stall += 1;
        }

        // Eq. 14: evaporation, then each depositing ant's share.
        pher.evaporate(rho);
        let progress = (iteration as f64 / params.iterations.max(1) as f64)
            .max(budget.used().unwrap_or(0.0))
            .clamp(0.0, 1.0);
        let mut lay = |order: &[u32], amount: f64| {
            for i in 0..order.len() {
                let (a, b) = (order[i] as usize, order[(i + 1) % order.len()] as usize);
                pher.deposit(&cand, a, b, amount, symmetric);
            }
        };
        match params.variant {
            Variant::Plain => {
                for ant in &ants {
                    lay(&ant.order, params.fuzzy_k / ant.cost);
                }
            }
            Variant::PaperFuzzy | Variant::FuzzyMmas => {
                for ant in &ants {
                    let quality = fuzzy::normalise(ant.cost, ib_cost, worst);
                    let q = fuzzy::deposit(progress, quality, params.fuzzy_k);
                    lay(&ant.order, q / ant.cost);
                }
            }
            Variant::Mmas => {
                // Iteration-best mostly; the best so far every fifth iteration keeps the
                // search near it (Stützle & Hoos's schedule with local search).
                if iteration.is_multiple_of(5) {
                    lay(&best.order, 1.0 / best_cost);
                } else {
                    lay(&ants[ib].order, 1.0 / ib_cost);
                }
            }
        }
        if params.variant.bounded() && stall > 0 && stall.is_multiple_of(STAGNATION) {
            // MMAS restart: the trails have converged without progress.
            reset(&mut pher, best_cost);
        }
        if stall_limit.is_some_and(|l| stall >= l) {
            break StopReason::Degenerated;
        }
    };
    let order = to_shape(&best.order, shape);
    Solution {
        order,
        cost: best_cost,
        iterations: iteration,
        reason,
    }
}
