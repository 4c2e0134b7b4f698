//! Tiny instances solved exactly by Held–Karp dynamic programming: the planner asks for many
//! routes of a handful of nodes, and for those an exact answer is cheaper than a colony.
//! Works for asymmetric costs too.

use super::{Costs, Shape};

/// Largest instance solved exactly (2^11 · 11² ≈ 250 000 steps).
pub const MAX_NODES: usize = 12;

pub fn solve(costs: &dyn Costs, shape: Shape) -> Vec<usize> {
    let n = costs.len();
    match shape {
        Shape::Closed if n <= 1 => (0..n).collect(),
        Shape::Path { start, .. } if n == 1 => vec![start],
        Shape::Closed => {
            let mut order = vec![0];
            order.extend(best_path(costs, 0, None));
            order
        }
        Shape::Path { start, end } => {
            let mut order = vec![start];
            order.extend(best_path(costs, start, Some(end)));
            order
        }
    }
}

/// The nodes after `first` in the cheapest order: ending at `last` if given (a path), or
/// returning to `first` (a closed tour).
fn best_path(costs: &dyn Costs, first: usize, last: Option<usize>) -> Vec<usize> {
    let n = costs.len();
    // The free nodes: all but `first` (and `last`, which closes the path).
    let free: Vec<usize> = (0..n).filter(|&v| v != first && Some(v) != last).collect();
    let m = free.len();
    if m == 0 {
        return last.into_iter().collect();
    }
    let full = (1usize << m) - 1;
    // dp[set][j]: cheapest walk from `first` over `set`, ending at free[j] (j in set).
    let mut dp = vec![f64::INFINITY; (full + 1) * m];
    let mut from = vec![u8::MAX; (full + 1) * m];
    for j in 0..m {
        dp[(1 << j) * m + j] = costs.cost(first, free[j]);
    }
    for set in 1..=full {
        for j in 0..m {
            let here = dp[set * m + j];
            if set & (1 << j) == 0 || here.is_infinite() {
                continue;
            }
            for k in 0..m {
                if set & (1 << k) != 0 {
                    continue;
                }
                let next = set | (1 << k);
                let c = here + costs.cost(free[j], free[k]);
                if c < dp[next * m + k] {
                    dp[next * m + k] = c;
                    from[next * m + k] = j as u8;
                }
            }
        }
    }
    let close = last.unwrap_or(first);
    let mut j = (0..m)
        .min_by(|&a, &b| {
            let ca = dp[full * m + a] + costs.cost(free[a], close);
            let cb = dp[full * m + b] + costs.cost(free[b], close);
            ca.total_cmp(&cb)
        })
        .unwrap_or(0);
    let mut set = full;
    let mut rev = Vec::with_capacity(m);
    loop {
        rev.push(free[j]);
        let p = from[set * m + j];
        set &= !(1 << j);
        if p == u8::MAX {
            break;
        }
        j = p as usize;
    }
    rev.reverse();
    rev.extend(last);
    rev
}
