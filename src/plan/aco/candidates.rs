//! Nearest-neighbour candidate lists: for every node, the `k` nodes it is cheapest to go to,
//! nearest first (ties by index, so the lists are deterministic).

use super::Costs;

pub struct Candidates {
    k: usize,
    list: Vec<u32>,
}

impl Candidates {
    pub fn build(costs: &dyn Costs, k: usize) -> Self {
        let n = costs.len();
        let k = k.min(n.saturating_sub(1)).max(1);
        let mut list = Vec::with_capacity(n * k);
        let mut row: Vec<(f64, u32)> = Vec::with_capacity(n);
        for i in 0..n {
            row.clear();
            row.extend(
                (0..n)
                    .filter(|&j| j != i)
                    .map(|j| (costs.cost(i, j), j as u32)),
            );
            let by = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
            if row.len() > k {
                row.select_nth_unstable_by(k - 1, by);
                row.truncate(k);
            }
            row.sort_unstable_by(by);
            list.extend(row.iter().map(|&(_, j)| j));
        }
        Candidates { k, list }
    }

    pub fn k(&self) -> usize {
        self.k
    }

    pub fn of(&self, i: usize) -> &[u32] {
        &self.list[i * self.k..(i + 1) * self.k]
    }
}
