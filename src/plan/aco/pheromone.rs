//! Pheromone trails: storage, evaporation and deposit (Eq. 14), MAX–MIN bounds.
//!
//! With candidate-list construction only candidate edges carry a trail (n·k values, as in
//! Focused ACO); the paper's construction needs every edge (n² values). Evaporation is lazy:
//! trails are stored divided by a running factor, so `τ ← ρ τ` on every edge is one
//! multiplication instead of n² — the colony runs thousands of cheap iterations on large
//! instances and a full sweep per iteration would dominate.

use super::candidates::Candidates;

pub struct Pheromone {
    n: usize,
    /// Dense (n² values, row-major) or sparse (per node, aligned with its candidate list).
    dense: bool,
    k: usize,
    stored: Vec<f64>,
    /// Actual trail = stored · factor.
    factor: f64,
    bounds: Option<(f64, f64)>,
}

impl Pheromone {
    pub fn new(n: usize, cand: Option<&Candidates>, initial: f64) -> Self {
        let (dense, k) = match cand {
            Some(c) => (false, c.k()),
            None => (true, n),
        };
        Pheromone {
            n,
            dense,
            k,
            stored: vec![initial; n * k],
            factor: 1.0,
            bounds: None,
        }
    }

    /// Reset every trail to `value` (MMAS restarts at τ_max).
    pub fn reset(&mut self, value: f64) {
        self.stored.fill(value);
        self.factor = 1.0;
    }

    pub fn set_bounds(&mut self, min: f64, max: f64) {
        self.bounds = Some((min, max.max(min)));
    }

    fn slot(&self, cand: &Candidates, i: usize, j: usize) -> Option<usize> {
        if self.dense {
            Some(i * self.n + j)
        } else {
            cand.of(i)
                .iter()
                .position(|&c| c as usize == j)
                .map(|s| i * self.k + s)
        }
    }

    /// Trail on the `s`-th slot of node `i` (the `s`-th candidate, or node `s` when dense).
    pub fn at(&self, i: usize, s: usize) -> f64 {
        let t = self.stored[i * self.k + s] * self.factor;
        match self.bounds {
            Some((lo, hi)) => t.clamp(lo, hi),
            None => t,
        }
    }

    /// τ ← ρ τ on every edge.
    pub fn evaporate(&mut self, rho: f64) {
        self.factor *= rho;
        if self.factor < 1e-150 {
            let f = self.factor;
            self.stored.iter_mut().for_each(|t| *t *= f);
            self.factor = 1.0;
        }
    }

    /// τ_ij += amount (and τ_ji when `symmetric`), respecting the bounds.
    pub fn deposit(&mut self, cand: &Candidates, i: usize, j: usize, amount: f64, symmetric: bool) {
        self.deposit_one(cand, i, j, amount);
        if symmetric {
            self.deposit_one(cand, j, i, amount);
        }
    }

    fn deposit_one(&mut self, cand: &Candidates, i: usize, j: usize, amount: f64) {
        let Some(s) = self.slot(cand, i, j) else {
            return;
        };
        let f = self.factor;
        let t = &mut self.stored[s];
        match self.bounds {
            Some((lo, hi)) => *t = ((*t).max(lo / f) + amount / f).min(hi / f),
            None => *t += amount / f,
        }
    }
}
