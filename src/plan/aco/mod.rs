//! The route engine every planning level uses: given costs between nodes, an order that visits
//! each node once, as a closed tour or as a path with fixed ends.
//!
//! PLACEHOLDER: the interface is the one the planner codes against; the body is a
//! nearest-neighbour tour improved by 2-opt until the fuzzy ant colony (issue 3) replaces it.

use thiserror::Error;

/// Travel costs between nodes `0..len()`. Implementations must be cheap to call: the colony
/// calls `cost` millions of times.
pub trait Costs: Sync {
    fn len(&self) -> usize;
    fn cost(&self, from: usize, to: usize) -> f64;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A dense cost matrix, row-major.
#[derive(Clone, Debug)]
pub struct DenseCosts {
    n: usize,
    data: Vec<f64>,
}

impl DenseCosts {
    pub fn from_fn(n: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let mut data = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                data.push(if i == j { 0.0 } else { f(i, j) });
            }
        }
        DenseCosts { n, data }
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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// The paper's colony: fuzzy-controlled deposit, no pheromone bounds.
    PaperFuzzy,
    /// Ant System without the fuzzy controller.
    Plain,
    /// MAX–MIN Ant System.
    Mmas,
    /// MAX–MIN bounds with the fuzzy deposit on top.
    FuzzyMmas,
}

#[derive(Clone, Debug)]
pub struct Params {
    pub variant: Variant,
    pub ants: usize,
    pub iterations: usize,
    pub local_search: bool,
    pub seed: u64,
    pub threads: usize,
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
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// Node indices in visiting order (see [`Shape`]).
    pub order: Vec<usize>,
    /// Sum of the costs along the order (including the closing edge of a closed tour).
    pub cost: f64,
    pub iterations: usize,
}

#[derive(Debug, Error, PartialEq)]
pub enum AcoError {
    #[error("path endpoint {0} is not a node (there are {1})")]
    BadEndpoint(usize, usize),
    #[error("a path from a node to itself needs exactly one node, got {0}")]
    DegeneratePath(usize),
}

/// Cost of `order` under `shape`.
pub fn order_cost(costs: &dyn Costs, shape: Shape, order: &[usize]) -> f64 {
    let mut c: f64 = order.windows(2).map(|w| costs.cost(w[0], w[1])).sum();
    if shape == Shape::Closed && order.len() > 1 {
        c += costs.cost(order[order.len() - 1], order[0]);
    }
    c
}

/// Find a cheap order. `stop` is polled between iterations; returning true ends the search
/// with the best order so far (the caller owns the clock, so this stays pure).
pub fn solve(
    costs: &dyn Costs,
    shape: Shape,
    params: &Params,
    stop: &dyn Fn() -> bool,
) -> Result<Solution, AcoError> {
    let _ = (params, stop);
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
    if n == 0 {
        return Ok(Solution {
            order: vec![],
            cost: 0.0,
            iterations: 0,
        });
    }
    let (first, last) = match shape {
        Shape::Closed => (0, None),
        Shape::Path { start, end } => (start, if start == end { None } else { Some(end) }),
    };
    let mut order = vec![first];
    let mut used = vec![false; n];
    used[first] = true;
    if let Some(l) = last {
        used[l] = true;
    }
    while order.len() + usize::from(last.is_some()) < n {
        let cur = order[order.len() - 1];
        let next = (0..n)
            .filter(|&j| !used[j])
            .min_by(|&a, &b| costs.cost(cur, a).total_cmp(&costs.cost(cur, b)))
            .expect("unvisited node remains");
        used[next] = true;
        order.push(next);
    }
    if let Some(l) = last {
        order.push(l);
    }
    // 2-opt on the interior (symmetric costs assumed by the placeholder).
    let fixed_end = usize::from(matches!(shape, Shape::Path { .. }));
    let mut improved = true;
    while improved {
        improved = false;
        for i in 1..order.len().saturating_sub(1 + fixed_end) {
            for j in i + 1..order.len() - fixed_end {
                let mut candidate = order.clone();
                candidate[i..=j].reverse();
                if order_cost(costs, shape, &candidate) + 1e-12 < order_cost(costs, shape, &order) {
                    order = candidate;
                    improved = true;
                }
            }
        }
    }
    let cost = order_cost(costs, shape, &order);
    Ok(Solution {
        order,
        cost,
        iterations: 1,
    })
}
