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

fn in_segment(tour: &Tour, first: u32, len: usize, v: u32) -> bool {
    let n = tour.len();
    (tour.pos[v as usize] as usize + n - tour.pos[first as usize] as usize) % n < len
}
