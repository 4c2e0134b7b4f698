//! 2-opt and Or-opt on a closed tour, with neighbour lists and don't-look bits (a work queue
//! of nodes whose surroundings changed).
//!
//! The tour is an array with a position index; a 2-opt move reverses the shorter side. An
//! Or-opt move (a segment of 1–3 nodes moved elsewhere, either way round) is done as two or
//! three 2-opt moves. Assumes symmetric costs: a reversed segment costs what it cost before.
//! A fixed-endpoint path is a closed tour whose closing edge `fixed` is never removed.

use super::Costs;
use super::candidates::Candidates;

/// A closed tour as an array plus each node's position in it.
#[derive(Clone, Debug)]
pub struct Tour {
    pub order: Vec<u32>,
    pub pos: Vec<u32>,
}

impl Tour {
    pub fn new(n: usize) -> Self {
        Tour {
            order: Vec::with_capacity(n),
            pos: vec![0; n],
        }
    }

    pub fn set(&mut self, order: &[u32]) {
        self.order.clear();
        self.order.extend_from_slice(order);
        self.index();
    }

    pub fn index(&mut self) {
        for (p, &v) in self.order.iter().enumerate() {
            self.pos[v as usize] = p as u32;
        }
    }

    fn len(&self) -> usize {
        self.order.len()
    }

    pub fn succ(&self, v: u32) -> u32 {
        let p = self.pos[v as usize] as usize + 1;
        self.order[if p == self.len() { 0 } else { p }]
    }

    pub fn pred(&self, v: u32) -> u32 {
        let p = self.pos[v as usize] as usize;
        self.order[if p == 0 { self.len() - 1 } else { p - 1 }]
    }

    /// Reverse the stretch from position `i` forward to position `j` (cyclically), or the
    /// complement when that is shorter: the same cycle either way.
    fn reverse(&mut self, i: usize, j: usize) {
        let n = self.len();
        let inside = (j + n - i) % n + 1;
        let (mut a, mut b, len) = if 2 * inside <= n {
            (i, j, inside)
        } else {
            ((j + 1) % n, (i + n - 1) % n, n - inside)
        };
        for _ in 0..len / 2 {
            let (va, vb) = (self.order[a], self.order[b]);
            self.order[a] = vb;
            self.order[b] = va;
            self.pos[vb as usize] = a as u32;
            self.pos[va as usize] = b as u32;
            a = if a + 1 == n { 0 } else { a + 1 };
            b = if b == 0 { n - 1 } else { b - 1 };
        }
    }

    /// Remove edges (a,b) and (c,d), add (a,c) and (b,d); valid when, in one direction round
    /// the tour, b follows a and d follows c.
    fn exchange(&mut self, a: u32, b: u32, c: u32, d: u32) {
        if self.succ(a) == b {
            debug_assert_eq!(self.succ(c), d);
            self.reverse(self.pos[b as usize] as usize, self.pos[c as usize] as usize);
        } else {
            debug_assert_eq!(self.pred(c), d);
            self.reverse(self.pos[c as usize] as usize, self.pos[b as usize] as usize);
        }
    }
}

/// Nodes waiting to be examined (their don't-look bit is off).
pub struct Queue {
    items: std::collections::VecDeque<u32>,
    queued: Vec<bool>,
}

impl Queue {
    pub fn new(n: usize) -> Self {
        Queue {
            items: std::collections::VecDeque::with_capacity(n),
            queued: vec![false; n],
        }
    }

    pub fn push(&mut self, v: u32) {
        if !self.queued[v as usize] {
            self.queued[v as usize] = true;
            self.items.push_back(v);
        }
    }

    fn pop(&mut self) -> Option<u32> {
        let v = self.items.pop_front()?;
        self.queued[v as usize] = false;
        Some(v)
    }
}

pub struct LocalSearch<'a> {
    costs: &'a dyn Costs,
    cand: &'a Candidates,
    /// The edge a fixed-endpoint path closes with; never removed.
    fixed: Option<(u32, u32)>,
    /// Smallest gain worth a move (guards against cycling on rounding noise).
    eps: f64,
    /// How many candidates to scan per node.
    width: usize,
}

impl<'a> LocalSearch<'a> {
    pub fn new(
        costs: &'a dyn Costs,
        cand: &'a Candidates,
        fixed: Option<(u32, u32)>,
        eps: f64,
    ) -> Self {
        LocalSearch {
            costs,
            cand,
            fixed,
            eps,
            width: cand.k().min(10),
        }
    }

    fn c(&self, a: u32, b: u32) -> f64 {
        self.costs.cost(a as usize, b as usize)
    }

    fn is_fixed(&self, a: u32, b: u32) -> bool {
        match self.fixed {
            Some((x, y)) => (a == x && b == y) || (a == y && b == x),
            None => false,
        }
    }

    /// Improve `tour` until no node in `queue` (nor any node a move touches) yields a gain.
    pub fn run(&self, tour: &mut Tour, queue: &mut Queue) {
        if tour.len() < 8 {
            // Too small for the neighbourhood bookkeeping to be safe; the exact solver covers
            // such instances anyway.
            while queue.pop().is_some() {}
            return;
        }
        while let Some(a) = queue.pop() {
            if let Some(touched) = self.improve(tour, a) {
                for v in touched.into_iter().flatten() {
                    queue.push(v);
                }
            }
        }
    }

    /// Apply the first improving move around `a`; return the nodes whose edges changed.
    fn improve(&self, tour: &mut Tour, a: u32) -> Option<[Option<u32>; 6]> {
        self.two_opt(tour, a)
            .map(|t| [Some(t[0]), Some(t[1]), Some(t[2]), Some(t[3]), None, None])
            .or_else(|| self.or_opt(tour, a).map(|t| t.map(Some)))
    }

    fn two_opt(&self, tour: &mut Tour, a: u32) -> Option<[u32; 4]> {
        for forward in [true, false] {
            let an = if forward { tour.succ(a) } else { tour.pred(a) };
            if self.is_fixed(a, an) {
                continue;
            }
            let d1 = self.c(a, an);
            for &c in &self.cand.of(a as usize)[..self.width] {
                let g1 = d1 - self.c(a, c);
                if g1 <= self.eps {
                    break;
                }
                let cn = if forward { tour.succ(c) } else { tour.pred(c) };
                if c == an || cn == a || self.is_fixed(c, cn) {
                    continue;
                }
                let gain = g1 + self.c(c, cn) - self.c(an, cn);
                if gain > self.eps {
                    // forward: a→an … c→cn becomes a→c … an→cn.
                    tour.exchange(a, an, c, cn);
                    return Some([a, an, c, cn]);
                }
            }
        }
        None
    }

    fn or_opt(&self, tour: &mut Tour, a: u32) -> Option<[u32; 6]> {
        let n = tour.len();
        for len in 1..=3usize.min(n - 4) {
            for forward in [true, false] {
                // The segment has `a` at one end and runs `len` nodes in direction `forward`;
                // name it so that p → first … last → q runs forward.
                let mut other = a;
                for _ in 1..len {
                    other = if forward {
                        tour.succ(other)
                    } else {
                        tour.pred(other)
                    };
                }
                let (first, last) = if forward { (a, other) } else { (other, a) };
                let (p, q) = (tour.pred(first), tour.succ(last));
                if self.is_fixed(p, first) || self.is_fixed(last, q) {
                    continue;
                }
                let g0 = self.c(p, first) + self.c(last, q) - self.c(p, q);
                if g0 <= self.eps {
                    continue;
                }
                for (e, e_other) in [(first, last), (last, first)] {
                    for &c in &self.cand.of(e as usize)[..self.width] {
                        let g1 = g0 - self.c(c, e);
                        if g1 <= self.eps {
                            break;
                        }
                        if in_segment(tour, first, len, c) {
                            continue;
                        }
                        for d in [tour.succ(c), tour.pred(c)] {
                            if in_segment(tour, first, len, d) || self.is_fixed(c, d) {
                                continue;
                            }
                            let gain = g1 - self.c(e_other, d) + self.c(c, d);
                            if gain > self.eps {
                                self.move_segment(tour, p, first, last, q, c, d, e);
                                return Some([p, q, first, last, c, d]);
                            }
                        }
                    }
                }
            }
        }
        None
    }

    /// Move the segment p → first … last → q (forward round the array) to between the
    /// adjacent nodes c and d, with `ec` (first or last) next to c.
    #[allow(clippy::too_many_arguments)]
    fn move_segment(
        &self,
        tour: &mut Tour,
        p: u32,
        first: u32,
        last: u32,
        q: u32,
        c: u32,
        d: u32,
        ec: u32,
    ) {
        let eo = if ec == first { last } else { first };
        // A direction ("frame") in which P → F … L → Q and C → D both run forward.
        let (mut fp, mut ff, mut fl, mut fq, mut fc, mut fd) = if tour.succ(c) == d {
            (p, first, last, q, c, d)
        } else {
            (q, last, first, p, c, d)
        };
        if fd == fp {
            // C → P → F … L → Q: the mirror frame has C right after the segment instead.
            (fp, ff, fl, fq, fc, fd) = (fq, fl, ff, fp, fd, fc);
        }
        // The segment end that must end up next to the frame's C.
        let want = if fc == c { ec } else { eo };
        if fc == fq {
            // P → F … L → Q → D  becomes  P → Q → L … F → D.
            tour.exchange(fp, ff, fq, fd);
        } else {
            // P → C … Q → L … F → D, then P → Q … C → L … F → D.
            tour.exchange(fp, ff, fc, fd);
            tour.exchange(fp, fc, fq, fl);
        }
        if want != fl {
            // C → L … F → D  becomes  C → F … L → D.
            tour.exchange(fc, fl, ff, fd);
        }
    }
}

/// Or-opt for asymmetric costs: segments of 1–3 nodes moved elsewhere without reversing
/// anything, so every edge keeps its direction and the gains are exact. Plain first-improvement
/// over all positions (O(n²) per pass): the colony runs it on one tour per iteration, and only
/// when the costs are asymmetric, where the reversing moves above do not apply.
/// `order` is a closed tour; with `path`, it runs from its first to its last node, which stay.
pub fn directed_or_opt(costs: &dyn Costs, order: &mut Vec<u32>, path: bool, eps: f64) {
    let n = order.len();
    if n < 5 {
        return;
    }
    let c = |a: u32, b: u32| costs.cost(a as usize, b as usize);
    let mut rest: Vec<u32> = Vec::with_capacity(n);
    let mut improved = true;
    while improved {
        improved = false;
        'moves: for len in 1..=3usize {
            // Segment order[i .. i + len]; a path keeps its first and last node in place.
            let (lo, hi) = if path { (1, n - 1) } else { (0, n) };
            for i in lo..hi.saturating_sub(len - 1) {
                if i + len > hi {
                    break;
                }
                let (s0, s1) = (order[i], order[i + len - 1]);
                let p = order[(i + n - 1) % n];
                let q = order[(i + len) % n];
                // No pruning on `removed`: without the triangle inequality an insertion can
                // gain even when the removal does not.
                let removed = c(p, s0) + c(s1, q) - c(p, q);
                rest.clear();
                rest.extend_from_slice(&order[i + len..]);
                rest.extend_from_slice(&order[..i]);
                // rest is the cycle q … p; insert between rest[j] and rest[j + 1].
                let m = rest.len();
                let edges = if path { m - 1 } else { m };
                for j in 0..edges {
                    let (a, b) = (rest[j], rest[(j + 1) % m]);
                    if a == p && b == q {
                        continue;
                    }
                    if path && !order_in_path(order, &rest, j) {
                        continue;
                    }
                    let added = c(a, s0) + c(s1, b) - c(a, b);
                    if removed - added > eps {
                        let seg: Vec<u32> = order[i..i + len].to_vec();
                        let mut out = Vec::with_capacity(n);
                        out.extend_from_slice(&rest[..=j]);
                        out.extend_from_slice(&seg);
                        out.extend_from_slice(&rest[j + 1..]);
                        if path {
                            // Back to first … last: rotate so the original first node leads.
                            let first = order[0];
                            let at = out.iter().position(|&v| v == first).unwrap_or(0);
                            out.rotate_left(at);
                        }
                        *order = out;
                        improved = true;
                        break 'moves;
                    }
                }
            }
        }
    }
}

/// In a path, the closing edge last → first is not an edge: skip inserting there.
fn order_in_path(order: &[u32], rest: &[u32], j: usize) -> bool {
    let (first, last) = (order[0], order[order.len() - 1]);
    !(rest[j] == last && rest[(j + 1) % rest.len()] == first)
}

fn in_segment(tour: &Tour, first: u32, len: usize, v: u32) -> bool {
    let n = tour.len();
    (tour.pos[v as usize] as usize + n - tour.pos[first as usize] as usize) % n < len
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::aco::DenseCosts;

    /// The tour as a cycle read from `from` in the direction where `next` follows it.
    fn cycle(t: &Tour, from: u32, next: u32) -> Vec<u32> {
        let forward = t.succ(from) == next;
        let mut out = vec![from];
        let mut v = from;
        for _ in 1..t.len() {
            v = if forward { t.succ(v) } else { t.pred(v) };
            out.push(v);
        }
        out
    }

    fn line(n: usize) -> (DenseCosts, Candidates) {
        let c = DenseCosts::from_fn(n, |i, j| (i as f64 - j as f64).abs());
        let k = Candidates::build(&c, 10);
        (c, k)
    }

    #[test]
    fn or_opt_moves_land_where_asked_both_ways_round() {
        let (c, k) = line(16);
        let ls = LocalSearch::new(&c, &k, None, 1e-9);
        // Segment 3 4 5 (p = 2, q = 6) to between 10 and 11, each end next to 10 in turn,
        // and between 11 and 10 named the other way round.
        for (cc, d, ec, want) in [
            (
                10,
                11,
                3,
                vec![0, 1, 2, 6, 7, 8, 9, 10, 3, 4, 5, 11, 12, 13, 14, 15],
            ),
            (
                10,
                11,
                5,
                vec![0, 1, 2, 6, 7, 8, 9, 10, 5, 4, 3, 11, 12, 13, 14, 15],
            ),
            (
                11,
                10,
                3,
                vec![0, 1, 2, 6, 7, 8, 9, 10, 5, 4, 3, 11, 12, 13, 14, 15],
            ),
            (
                6,
                7,
                3,
                vec![0, 1, 2, 6, 3, 4, 5, 7, 8, 9, 10, 11, 12, 13, 14, 15],
            ),
            (
                1,
                2,
                5,
                vec![0, 1, 5, 4, 3, 2, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15],
            ),
            (
                15,
                0,
                5,
                vec![0, 1, 2, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 5, 4, 3],
            ),
        ] {
            let mut t = Tour::new(16);
            t.set(&(0..16).collect::<Vec<u32>>());
            ls.move_segment(&mut t, 2, 3, 5, 6, cc, d, ec);
            assert_eq!(cycle(&t, 0, want[1]), want, "c={cc} d={d} ec={ec}");
        }
    }

    #[test]
    fn local_search_keeps_a_permutation_and_the_fixed_edge() {
        let n = 60;
        let pts: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let a = i as f64 * 2.399;
                (
                    (a * 7.1).sin() * 50.0 + (i as f64 * 0.37).cos() * 30.0,
                    (a * 3.3).cos() * 50.0,
                )
            })
            .collect();
        let c = DenseCosts::from_fn(n, |i, j| {
            ((pts[i].0 - pts[j].0).powi(2) + (pts[i].1 - pts[j].1).powi(2)).sqrt()
        });
        let k = Candidates::build(&c, 12);
        let cost = |t: &Tour| -> f64 {
            (0..n)
                .map(|i| c.cost(t.order[i] as usize, t.order[(i + 1) % n] as usize))
                .sum()
        };
        for shift in 0..5u32 {
            // A poor start: every seventh node.
            let order: Vec<u32> = (0..n as u32).map(|i| (i * 7 + shift) % n as u32).collect();
            let (a, b) = (order[10], order[11]);
            let ls = LocalSearch::new(&c, &k, Some((a, b)), 1e-9);
            let mut t = Tour::new(n);
            t.set(&order);
            let before = cost(&t);
            let mut q = Queue::new(n);
            order.iter().for_each(|&v| q.push(v));
            ls.run(&mut t, &mut q);
            let mut sorted = t.order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>());
            assert!(t.succ(a) == b || t.pred(a) == b, "fixed edge removed");
            assert!(cost(&t) < 0.5 * before, "{} vs {before}", cost(&t));
            for (p, &v) in t.order.iter().enumerate() {
                assert_eq!(t.pos[v as usize] as usize, p);
            }
        }
    }
}

#[cfg(test)]
mod directed_tests {
    use super::*;
    use crate::plan::aco::DenseCosts;
    use rand::{RngExt, SeedableRng};

    fn cost(c: &DenseCosts, o: &[u32], path: bool) -> f64 {
        let n = o.len();
        let edges = if path { n - 1 } else { n };
        (0..edges)
            .map(|i| c.cost(o[i] as usize, o[(i + 1) % n] as usize))
            .sum()
    }

    #[test]
    fn directed_or_opt_improves_keeps_ends_and_leaves_no_single_move() {
        let n = 25;
        for seed in 0..6u64 {
            let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let m: Vec<f64> = (0..n * n).map(|_| r.random::<f64>() * 100.0).collect();
            let c = DenseCosts::from_fn(n, |i, j| m[i * n + j]);
            for path in [false, true] {
                let mut o: Vec<u32> = (0..n as u32).collect();
                let before = cost(&c, &o, path);
                directed_or_opt(&c, &mut o, path, 1e-9);
                let after = cost(&c, &o, path);
                assert!(after < before, "{after} vs {before}");
                let mut sorted = o.clone();
                sorted.sort_unstable();
                assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>());
                if path {
                    assert_eq!((o[0], o[n - 1]), (0, n as u32 - 1));
                }
                // No single interior node can move anywhere for a gain.
                let lo = usize::from(path);
                for i in lo..n - lo {
                    for j in 0..n {
                        let mut t = o.clone();
                        let v = t.remove(i);
                        if j > t.len() || (path && (j == 0 || j == t.len())) {
                            continue;
                        }
                        t.insert(j, v);
                        if path && (t[0] != o[0] || t[n - 1] != o[n - 1]) {
                            continue;
                        }
                        assert!(
                            cost(&c, &t, path) >= after - 1e-6,
                            "seed {seed} i {i} j {j}"
                        );
                    }
                }
            }
        }
    }
}
