//! The route engine every planning level uses: given costs between nodes, an order that visits
//! each node once, as a closed tour or as a path with fixed ends.
//!
//! The engine is the paper's fuzzy ant colony (Section 3.2, Algorithm 2, Eq. 13–15, Tables
//! 2–3) with what the best ant colonies add: candidate lists, 2-opt + Or-opt local search with
//! neighbour lists and don't-look bits, MAX–MIN pheromone bounds and a focused construction
//! (ants rebuild only part of the best tour, after Skinderowicz's Focused ACO) so that the
//! local search only has to repair a few edges per ant. The paper's own colony stays selectable
//! through [`Variant`], [`Construction`] and [`Params::local_search`].
//!
//! Submodules, one job each: `candidates` (nearest-neighbour lists), [`fuzzy`] (the
//! controller of Tables 2–3), `pheromone` (trails, evaporation, bounds), `construct` (one
//! ant's walk, Eq. 13), `local_search` (2-opt + Or-opt), `exact` (up to 12 nodes by
//! Held–Karp dynamic programming), `colony` (the loop of Algorithm 2), `rng` (per-ant streams).
//! All of it is written here rather than taken from a crate: no maintained Rust crate offers
//! an ant colony with these variants, fixed-end paths and a cost callback, and the colony is
//! the subject of the paper this project implements.
//!
//! Determinism: every ant draws from its own random stream seeded from `(seed, iteration,
//! ant)`, ants are reduced in index order, so the result depends on the seed only — not on the
//! thread count. A run cut short by a clock-driven `stop` is of course only as reproducible as
//! the moment the clock fires.
//!
//! Costs: any finite non-negative costs. 2-opt and the segment-reversing Or-opt assume
//! symmetric costs, so they run only when [`Costs::is_symmetric`] says so; on asymmetric costs
//! the iteration's best ant gets a direction-keeping Or-opt instead (slower, O(n²) a pass, but
//! exact). Lengths are always exact: every reported cost is recomputed from the order with the
//! caller's own costs.

mod candidates;
mod colony;
mod construct;
mod exact;
pub mod fuzzy;
mod local_search;
mod pheromone;
mod rng;

use thiserror::Error;

/// Travel costs between nodes `0..len()`. Implementations must be cheap to call: the colony
/// calls `cost` millions of times.
pub trait Costs: Sync {
    fn len(&self) -> usize;
    fn cost(&self, from: usize, to: usize) -> f64;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Whether `cost(i, j) == cost(j, i)` for all pairs; the local search needs it. The default
    /// checks every pair (O(n²) calls, once per solve); implementations that know the answer
    /// should say so.
    fn is_symmetric(&self) -> bool {
        let n = self.len();
        (0..n).all(|i| (i + 1..n).all(|j| nearly_equal(self.cost(i, j), self.cost(j, i))))
    }
}

fn nearly_equal(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// A dense cost matrix, row-major.
#[derive(Clone, Debug)]
pub struct DenseCosts {
    n: usize,
    data: Vec<f64>,
    symmetric: bool,
}

impl DenseCosts {
    pub fn from_fn(n: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let mut data = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                data.push(if i == j { 0.0 } else { f(i, j) });
            }
        }
        let symmetric =
            (0..n).all(|i| (i + 1..n).all(|j| nearly_equal(data[i * n + j], data[j * n + i])));
        DenseCosts { n, data, symmetric }
    }

    pub fn euclidean(points: &[crate::units::Point2]) -> Self {
        Self::from_fn(points.len(), |i, j| points[i].distance(points[j]).0)
    }
}

impl Costs for DenseCosts {
    fn len(&self) -> usize {
        self.n
    }
    fn cost(&self, from: usize, to: usize) -> f64 {
        self.data[from * self.n + to]
    }
    fn is_symmetric(&self) -> bool {
        self.symmetric
    }
}

/// What the order must look like.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// A cycle through every node; the order starts at node 0 and returns to it implicitly.
    Closed,
    /// A path through every node from `start` to `end` (which may be equal only when `len()`
    /// is 1). The order begins with `start` and ends with `end`.
    Path { start: usize, end: usize },
}

/// The pheromone rule. Trails start at τ0 = m / L (L: the first tour's length) for the
/// unbounded variants and at τ_max for the bounded ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// The paper's colony: fuzzy-controlled deposit, no pheromone bounds. Every ant k deposits
    /// q_k / L_k on its edges, q_k the controller's output in [K/5, K] (see [`fuzzy`]).
    PaperFuzzy,
    /// Ant System without the fuzzy controller: every ant deposits K / L_k.
    Plain,
    /// MAX–MIN Ant System: only the iteration's best ant deposits 1 / L (the best so far
    /// every fifth iteration); trails stay within [τ_min, τ_max], τ_max = 1 / ((1 − ρ) L_best),
    /// τ_min from `p_best`; trails are reset to τ_max after 50 iterations without progress.
    Mmas,
    /// MAX–MIN bounds and restarts with the fuzzy deposit on top: every ant deposits
    /// q_k / L_k as in [`Variant::PaperFuzzy`], clamped to [τ_min, τ_max].
    FuzzyMmas,
}

impl Variant {
    pub fn name(self) -> &'static str {
        match self {
            Variant::PaperFuzzy => "paper-fuzzy",
            Variant::Plain => "plain",
            Variant::Mmas => "mmas",
            Variant::FuzzyMmas => "fuzzy-mmas",
        }
    }

    pub fn bounded(self) -> bool {
        matches!(self, Variant::Mmas | Variant::FuzzyMmas)
    }

    pub fn fuzzy(self) -> bool {
        matches!(self, Variant::PaperFuzzy | Variant::FuzzyMmas)
    }
}

/// How an ant builds its tour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Construction {
    /// The paper's Eq. 13 over every node not in the tabu list.
    Paper,
    /// Eq. 13 restricted to the nearest-neighbour candidate list (nearest unvisited node when
    /// every candidate is taken).
    Candidates,
    /// Each ant starts from the best tour so far and rebuilds it by Eq. 13 over candidates
    /// until it has placed at least `new_edges` edges that tour lacks; after that it follows
    /// the best tour wherever it can. The local search then only repairs around the change.
    Focused { new_edges: usize },
}

#[derive(Clone, Debug)]
pub struct Params {
    pub variant: Variant,
    pub ants: usize,
    /// Iteration limit (Algorithm 2, Step 6). Also the scale of the fuzzy controller's
    /// iteration input (Eq. 15), together with [`Budget::used`].
    pub iterations: usize,
    /// 2-opt + Or-opt on every ant's tour (symmetric costs); direction-keeping Or-opt on each
    /// iteration's best tour (asymmetric costs).
    pub local_search: bool,
    pub seed: u64,
    /// Worker threads for the ants; the result does not depend on it.
    pub threads: usize,
    /// Relative importance of the trail (Eq. 13).
    pub alpha: f64,
    /// Relative importance of visibility η = 1/d (Eq. 13).
    pub beta: f64,
    /// Persistence of the trail (Eq. 14): `τ ← ρ τ + Δτ`.
    pub rho: f64,
    /// The fuzzy controller's top output K (Table 3); the deposits of the plain colony use Q = K.
    pub fuzzy_k: f64,
    /// Candidate list length (nearest neighbours per node).
    pub candidates: usize,
    pub construction: Construction,
    /// MMAS: probability that a converged colony rebuilds the best tour (sets τ_min).
    pub p_best: f64,
    /// Stop when this many iterations in a row brought no better tour: the colony keeps
    /// returning the same solution, i.e. it has degenerated (Algorithm 2, Step 6). `None`: run
    /// to the iteration limit or `stop`. On an instance of n nodes the colony stops after
    /// n / 2 such iterations already (at least 5) when that is fewer: with local search on
    /// every ant, a colony over the 15 targets of a subgroup has its tour after a few
    /// iterations, and the 50 that follow found nothing better on any scenario measured (the
    /// paper's and 100 to 10 000 generated targets: the same FY-1 km to 0.1 km, exposure and
    /// airframes) while they took a third of a 10 000-target plan's time.
    pub stall_limit: Option<usize>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            variant: Variant::FuzzyMmas,
            ants: 30,
            iterations: 200,
            local_search: true,
            seed: 1,
            threads: 2,
            alpha: 1.0,
            beta: 2.0,
            rho: 0.9,
            fuzzy_k: 1.0,
            candidates: 12,
            construction: Construction::Focused { new_edges: 8 },
            p_best: 0.1,
            stall_limit: Some(50),
        }
    }
}

impl Params {
    /// The paper's colony as published: fuzzy deposit, Eq. 13 over all nodes, no local search,
    /// ρ = 0.5 (a common Ant System setting; the paper gives no value).
    pub fn paper() -> Self {
        Params {
            variant: Variant::PaperFuzzy,
            local_search: false,
            rho: 0.5,
            construction: Construction::Paper,
            ..Params::default()
        }
    }
}

/// Why the search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The instance was small enough to solve exactly (or trivially).
    Exact,
    IterationLimit,
    /// The caller's `stop` (e.g. a time limit) fired.
    Stopped,
    /// No better tour for `stall_limit` iterations.
    Degenerated,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// Node indices in visiting order (see [`Shape`]).
    pub order: Vec<usize>,
    /// Sum of the costs along the order (including the closing edge of a closed tour).
    pub cost: f64,
    pub iterations: usize,
    pub reason: StopReason,
}

#[derive(Debug, Error, PartialEq)]
pub enum AcoError {
    #[error("path endpoint {0} is not a node (there are {1})")]
    BadEndpoint(usize, usize),
    #[error("a path from a node to itself needs exactly one node, got {0}")]
    DegeneratePath(usize),
    #[error("cost from node {from} to node {to} is {cost}, not a finite non-negative number")]
    BadCost { from: usize, to: usize, cost: f64 },
    #[error("the colony needs at least one ant")]
    NoAnts,
    #[error("the paper's construction keeps a trail on all n² edges; {0} nodes is too many (at most {max}), use candidate lists", max = MAX_DENSE_NODES)]
    TooLargeForDense(usize),
}

/// Largest instance for [`Construction::Paper`] (two n² tables of f64: 2 × 128 MB here).
pub const MAX_DENSE_NODES: usize = 4000;

/// Cost of `order` under `shape`.
pub fn order_cost(costs: &dyn Costs, shape: Shape, order: &[usize]) -> f64 {
    // Summed from +0.0: an empty float sum is −0.0, which would print as "-0".
    let mut c = 0.0;
    for w in order.windows(2) {
        c += costs.cost(w[0], w[1]);
    }
    if shape == Shape::Closed && order.len() > 1 {
        c += costs.cost(order[order.len() - 1], order[0]);
    }
    c
}

/// The caller's clock, seen from inside the pure engine.
pub trait Budget {
    /// True when the search must end now with the best order so far.
    fn stop(&self) -> bool;
    /// The fraction of the budget used so far, if the caller knows it (a time limit does);
    /// it feeds the fuzzy controller's iteration input.
    fn used(&self) -> Option<f64> {
        None
    }
    /// Called when the colony finds a better order (the CLI notes the time, for benchmarks).
    fn improved(&self, _cost: f64) {}
}

struct StopFn<'a>(&'a dyn Fn() -> bool);

impl Budget for StopFn<'_> {
    fn stop(&self) -> bool {
        (self.0)()
    }
}

/// Find a cheap order. `stop` is polled between iterations; returning true ends the search
/// with the best order so far (the caller owns the clock, so this stays pure).
pub fn solve(
    costs: &dyn Costs,
    shape: Shape,
    params: &Params,
    stop: &dyn Fn() -> bool,
) -> Result<Solution, AcoError> {
    solve_with_budget(costs, shape, params, &StopFn(stop))
}

/// [`solve`] with a budget that can also tell how much of itself is used.
pub fn solve_with_budget(
    costs: &dyn Costs,
    shape: Shape,
    params: &Params,
    budget: &dyn Budget,
) -> Result<Solution, AcoError> {
    let n = costs.len();
    if let Shape::Path { start, end } = shape {
        for e in [start, end] {
            if e >= n {
                return Err(AcoError::BadEndpoint(e, n));
            }
        }
        if start == end && n != 1 {
            return Err(AcoError::DegeneratePath(n));
        }
    }
    if params.ants == 0 {
        return Err(AcoError::NoAnts);
    }
    if params.construction == Construction::Paper && n > MAX_DENSE_NODES {
        return Err(AcoError::TooLargeForDense(n));
    }
    if n <= exact::MAX_NODES {
        check_costs(costs)?;
        let order = exact::solve(costs, shape);
        let cost = order_cost(costs, shape, &order);
        return Ok(Solution {
            order,
            cost,
            iterations: 0,
            reason: StopReason::Exact,
        });
    }
    // A full check is O(n²); the candidate lists cost as much anyway.
    check_costs(costs)?;
    let mut sol = colony::run(costs, shape, params, budget);
    sol.cost = order_cost(costs, shape, &sol.order);
    Ok(sol)
}

fn check_costs(costs: &dyn Costs) -> Result<(), AcoError> {
    let n = costs.len();
    for from in 0..n {
        for to in 0..n {
            if from != to {
                let cost = costs.cost(from, to);
                if !(cost.is_finite() && cost >= 0.0) {
                    return Err(AcoError::BadCost { from, to, cost });
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
