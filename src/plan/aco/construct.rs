//! One ant's walk (Algorithm 2, Step 2): from a start node, the next node by the random
//! proportional rule of Eq. 13 among the nodes not in its tabu list.

use super::Costs;
use super::candidates::Candidates;
use super::local_search::Tour;
use super::pheromone::Pheromone;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// What the ants of one iteration share.
pub struct Shared<'a> {
    pub costs: &'a dyn Costs,
    pub cand: &'a Candidates,
    pub pher: &'a Pheromone,
    pub alpha: f64,
    /// Dense mode (the paper's rule over all nodes): η^β for every pair, row-major.
    pub eta_beta_all: Option<&'a [f64]>,
    /// Candidate mode: τ^α η^β per candidate slot, refreshed each iteration.
    pub choice: &'a [f64],
    /// A path's ends: the ant starts at the first and reaches the second last.
    pub ends: Option<(u32, u32)>,
    /// Focused mode: the tour to rebuild and how many new edges to place at least.
    pub source: Option<(&'a Tour, usize)>,
    pub symmetric: bool,
}

/// Per-thread scratch space, reused across ants.
pub struct Scratch {
    /// `visited[v] == stamp` marks v as in the tabu list of the current ant.
    visited: Vec<u32>,
    stamp: u32,
    weights: Vec<f64>,
}

impl Scratch {
    pub fn new(n: usize) -> Self {
        Scratch {
            visited: vec![0; n],
            stamp: 0,
            weights: Vec::with_capacity(n),
        }
    }

    fn next_ant(&mut self) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.visited.fill(0);
            self.stamp = 1;
        }
    }
}

/// Build a closed tour into `out` (a path is closed by its end → start edge).
pub fn build(sh: &Shared, rng: &mut ChaCha8Rng, sc: &mut Scratch, out: &mut Vec<u32>) {
    let n = sh.costs.len();
    sc.next_ant();
    let stamp = sc.stamp;
    out.clear();
    let start = match sh.ends {
        Some((s, e)) => {
            sc.visited[e as usize] = stamp;
            s
        }
        None => rng.random_range(0..n as u32),
    };
    sc.visited[start as usize] = stamp;
    out.push(start);
    let free = n - usize::from(sh.ends.is_some());
    let mut new_edges = 0usize;
    let mut cur = start;
    // Follow the source tour in the direction that leaves a path's start away from its end
    // (the array may hold the tour either way round).
    let forward = match (sh.source, sh.ends) {
        (Some((src, _)), Some((_, e))) => src.succ(start) != e,
        _ => true,
    };
    while out.len() < free {
        let next = match sh.source {
            Some((src, want)) => {
                let (s, p) = if forward {
                    (src.succ(cur), src.pred(cur))
                } else {
                    (src.pred(cur), src.succ(cur))
                };
                if new_edges >= want && sc.visited[s as usize] != stamp {
                    s
                } else {
                    let v = by_candidates(sh, rng, sc, cur);
                    if v != s && !(sh.symmetric && v == p) {
                        new_edges += 1;
                    }
                    v
                }
            }
            None if sh.eta_beta_all.is_some() => over_all(sh, rng, sc, cur),
            None => by_candidates(sh, rng, sc, cur),
        };
        sc.visited[next as usize] = stamp;
        out.push(next);
        cur = next;
    }
    if let Some((_, e)) = sh.ends {
        out.push(e);
    }
}

fn roulette(rng: &mut ChaCha8Rng, weights: &[f64], total: f64) -> usize {
    let mut r = rng.random::<f64>() * total;
    for (i, &w) in weights.iter().enumerate() {
        r -= w;
        if r < 0.0 && w > 0.0 {
            return i;
        }
    }
    // Rounding left r ≥ 0: the last positive weight.
    weights.iter().rposition(|&w| w > 0.0).unwrap_or(0)
}

/// Eq. 13 restricted to `cur`'s candidates; the nearest free node if all are taken.
fn by_candidates(sh: &Shared, rng: &mut ChaCha8Rng, sc: &mut Scratch, cur: u32) -> u32 {
    let i = cur as usize;
    let list = sh.cand.of(i);
    let k = list.len();
    sc.weights.clear();
    let mut total = 0.0;
    for (s, &j) in list.iter().enumerate() {
        let w = if sc.visited[j as usize] == sc.stamp {
            0.0
        } else {
            sh.choice[i * k + s]
        };
        total += w;
        sc.weights.push(w);
    }
    if total > 0.0 && total.is_finite() {
        return list[roulette(rng, &sc.weights, total)];
    }
    if let Some(s) = list
        .iter()
        .position(|&j| sc.visited[j as usize] != sc.stamp)
    {
        // Free candidates whose weights underflowed: take the nearest of them.
        return list[s];
    }
    nearest_free(sh.costs, sc, cur)
}

fn nearest_free(costs: &dyn Costs, sc: &Scratch, cur: u32) -> u32 {
    let mut best = (f64::INFINITY, u32::MAX);
    for j in 0..costs.len() {
        if sc.visited[j] != sc.stamp {
            let c = costs.cost(cur as usize, j);
            if c < best.0 || best.1 == u32::MAX {
                best = (c, j as u32);
            }
        }
    }
    best.1
}

/// The paper's Eq. 13 over every node outside the tabu list.
fn over_all(sh: &Shared, rng: &mut ChaCha8Rng, sc: &mut Scratch, cur: u32) -> u32 {
    let n = sh.costs.len();
    let i = cur as usize;
    let eb = sh.eta_beta_all.unwrap_or(&[]);
    sc.weights.clear();
    let mut total = 0.0;
    for j in 0..n {
        let w = if sc.visited[j] == sc.stamp {
            0.0
        } else {
            let t = sh.pher.at(i, j);
            let t = if sh.alpha == 1.0 { t } else { t.powf(sh.alpha) };
            t * eb[i * n + j]
        };
        total += w;
        sc.weights.push(w);
    }
    if total > 0.0 && total.is_finite() {
        return roulette(rng, &sc.weights, total) as u32;
    }
    nearest_free(sh.costs, sc, cur)
}
