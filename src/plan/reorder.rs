//! A sortie's target order priced by what is flown: a 2-opt and Or-opt pass over the order
//! of one sensor's route, every move measured on the sensor's own geometry (the S-2
//! disc-touching points, the S-1 imaging legs and their headings) rather than on the target
//! centres the route engine orders by.
//!
//! The route engine (levels 2–4) orders a sortie's targets by the distances between their
//! centres, subgroup by subgroup. What the sortie flies is another tour: through a point of
//! each S-2 disc, or along an offset imaging leg per S-1 target. A disc crossed on the way to
//! another, a leg that points the other way round, a target better met from a neighbouring
//! subgroup: the centres cannot see them. The pass here starts from the engine's order and its
//! flown geometry and takes only moves that shorten the flown tour as it then is:
//! - **S-2**: the visit points are fixed while the order moves. A 2-opt reversal or the
//!   relocation of a chain of up to [`CHAIN`] targets is priced exactly on those points; a lone
//!   target's relocation gets a new visit point, the best on its disc between its new
//!   neighbours. After each pass the points settle again for the new order
//!   ([`sensors::touch`]).
//! - **S-1**: the legs' headings are fixed while the order moves. Relocating a chain keeps its
//!   headings; a lone target relocated gets the heading that suits its new neighbours; a 2-opt
//!   reversal flies every reversed leg the other way (which moves it to the target's other
//!   side), priced exactly from prefix sums. After each pass the headings are refined again
//!   ([`sensors::refine_headings`]).
//!
//! Every move is priced on a tour that can be flown, and the settling after a pass never
//! lengthens it, so the pass never returns a longer route than it was given. Deterministic: the
//! moves are tried in a fixed order, the first that saves is taken.

use crate::plan::sensors::{self, ImagingLeg};
use crate::units::{Km, Point2};

/// Longest chain of consecutive targets an Or-opt move relocates.
const CHAIN: usize = 10;

/// Passes of moves; each pass ends with the geometry settled again.
const PASSES: usize = 8;

/// Improving moves a pass may take before the geometry is settled again.
const MOVES_PER_PASS: usize = 400;

/// A move must save at least this much, km.
const EPS: f64 = 1e-7;

/// Up to [`PASSES`] passes of up to [`MOVES_PER_PASS`] first-improvement moves (`step` makes
/// one and says whether it did), the geometry settled by `settle` after each pass that moved;
/// ends at the first pass without a move.
fn passes<S>(state: &mut S, mut step: impl FnMut(&mut S) -> bool, mut settle: impl FnMut(&mut S)) {
    for _ in 0..PASSES {
        let mut moves = 0;
        while moves < MOVES_PER_PASS && step(state) {
            moves += 1;
        }
        if moves == 0 {
            break;
        }
        settle(state);
    }
}

/// The S-2 order over discs of radius `aim` round `centres`: a permutation of `0..n` and the
/// visit points in that order (indexed by position).
pub fn optical(base: Point2, centres: &[Point2], aim: Km) -> (Vec<usize>, sensors::Touch) {
    let n = centres.len();
    let mut order: Vec<usize> = (0..n).collect();
    let mut touch = sensors::touch(base, centres, aim, centres.to_vec());
    if n < 3 {
        return (order, touch);
    }
    let mut pts = touch.pts.clone();
    passes(
        &mut (&mut order, &mut pts, &mut touch),
        |(order, pts, _)| {
            two_opt_points(base, order, pts) || or_opt_points(base, centres, aim, order, pts)
        },
        |(order, pts, touch)| {
            let cs: Vec<Point2> = order.iter().map(|&i| centres[i]).collect();
            **touch = sensors::touch(base, &cs, aim, std::mem::take(*pts));
            **pts = touch.pts.clone();
        },
    );
    (order, touch)
}

/// The tour's vertices: base, the points, base.
fn ring(base: Point2, pts: &[Point2]) -> Vec<Point2> {
    let mut q = Vec::with_capacity(pts.len() + 2);
    q.push(base);
    q.extend_from_slice(pts);
    q.push(base);
    q
}

fn d(a: Point2, b: Point2) -> f64 {
    a.distance(b).0
}

/// The first 2-opt reversal that shortens the tour through the fixed points; taken.
fn two_opt_points(base: Point2, order: &mut [usize], pts: &mut [Point2]) -> bool {
    let q = ring(base, pts);
    let n = pts.len();
    // Ring positions 1..=n are the points; reverse q[i..=j].
    for i in 1..n {
        for j in i + 1..=n {
            let delta =
                d(q[i - 1], q[j]) + d(q[i], q[j + 1]) - d(q[i - 1], q[i]) - d(q[j], q[j + 1]);
            if delta < -EPS {
                order[i - 1..j].reverse();
                pts[i - 1..j].reverse();
                return true;
            }
        }
    }
    false
}

/// The first Or-opt relocation (a chain of up to [`CHAIN`] targets, either way round; a lone
/// target with a new visit point) that shortens the tour; taken.
fn or_opt_points(
    base: Point2,
    centres: &[Point2],
    aim: Km,
    order: &mut Vec<usize>,
    pts: &mut Vec<Point2>,
) -> bool {
    let q = ring(base, pts);
    let n = pts.len();
    for k in 1..=CHAIN.min(n - 1) {
        for i in 1..=n + 1 - k {
            // The chain is q[i..i + k]; its neighbours q[i - 1] and q[i + k].
            let (first, last) = (q[i], q[i + k - 1]);
            let saved = d(q[i - 1], first) + d(last, q[i + k]) - d(q[i - 1], q[i + k]);
            if saved <= EPS {
                continue;
            }
            let c = centres[order[i - 1]];
            for j in 0..=n {
                // Insert between q[j] and q[j + 1], outside the chain and its own gap.
                if j + 1 >= i && j < i + k {
                    continue;
                }
                let (a, b) = (q[j], q[j + 1]);
                let ab = d(a, b);
                let forward = d(a, first) + d(last, b) - ab;
                let backward = d(a, last) + d(first, b) - ab;
                let mut best = (forward.min(backward), backward < forward, None);
                if k == 1 && best.0 >= saved - EPS {
                    // A new visit point can only help if its disc is near enough.
                    let lower = d(a, c) + d(c, b) - 2.0 * aim.0 - ab;
                    if lower < saved - EPS {
                        let p = sensors::best_point_on_disc(a, b, c, aim);
                        let cost = d(a, p) + d(p, b) - ab;
                        if cost < best.0 {
                            best = (cost, false, Some(p));
                        }
                    }
                }
                if best.0 < saved - EPS {
                    let mut chain_o: Vec<usize> = order[i - 1..i - 1 + k].to_vec();
                    let mut chain_p: Vec<Point2> = pts[i - 1..i - 1 + k].to_vec();
                    if let Some(p) = best.2 {
                        chain_p[0] = p;
                    }
                    if best.1 {
                        chain_o.reverse();
                        chain_p.reverse();
                    }
                    relocate(order, i - 1, k, j, &chain_o);
                    relocate(pts, i - 1, k, j, &chain_p);
                    return true;
                }
            }
        }
    }
    false
}

/// Move the `k` items at `from` to just after ring position `j` (0: the front), as `chain`.
fn relocate<T: Clone>(v: &mut Vec<T>, from: usize, k: usize, j: usize, chain: &[T]) {
    // Ring position j is item j - 1; insertion after it is before item j.
    let mut at = j;
    v.drain(from..from + k);
    if at > from {
        at -= k;
    }
    for (o, x) in chain.iter().enumerate() {
        v.insert(at + o, x.clone());
    }
}

/// The S-1 order over `centres` with imaging legs `geo`: a permutation of `0..n` and each
/// leg's heading in that order (indexed by position).
pub fn side_looking(
    base: Point2,
    centres: &[Point2],
    geo: &ImagingLeg,
) -> (Vec<usize>, Vec<Point2>) {
    let n = centres.len();
    let mut order: Vec<usize> = (0..n).collect();
    let mut dirs = sensors::imaging_headings(base, centres, geo);
    if n < 3 {
        return (order, dirs);
    }
    passes(
        &mut (&mut order, &mut dirs),
        |(order, dirs)| {
            two_opt_legs(base, centres, geo, order, dirs)
                || or_opt_legs(base, centres, geo, order, dirs)
        },
        |(order, dirs)| {
            let cs: Vec<Point2> = order.iter().map(|&i| centres[i]).collect();
            sensors::refine_headings(base, &cs, geo, dirs);
        },
    );
    (order, dirs)
}

/// Leg starts and ends in order, with the base as a leg of no length at both ends.
fn legs(
    base: Point2,
    centres: &[Point2],
    geo: &ImagingLeg,
    order: &[usize],
    dirs: &[Point2],
) -> (Vec<Point2>, Vec<Point2>) {
    let n = order.len();
    let mut s = Vec::with_capacity(n + 2);
    let mut e = Vec::with_capacity(n + 2);
    s.push(base);
    e.push(base);
    for (k, &i) in order.iter().enumerate() {
        let (a, _, b) = geo.ends(centres[i], dirs[k]);
        s.push(a);
        e.push(b);
    }
    s.push(base);
    e.push(base);
    (s, e)
}

/// The legs flown backwards, along −d (ring positions 1..=n; the base as it is).
fn reversed_legs(
    centres: &[Point2],
    geo: &ImagingLeg,
    order: &[usize],
    dirs: &[Point2],
    s: &[Point2],
    e: &[Point2],
) -> (Vec<Point2>, Vec<Point2>) {
    let mut rs = s.to_vec();
    let mut re = e.to_vec();
    for k in 1..=order.len() {
        let (a, _, b) = geo.ends(centres[order[k - 1]], neg(dirs[k - 1]));
        rs[k] = a;
        re[k] = b;
    }
    (rs, re)
}

fn neg(p: Point2) -> Point2 {
    Point2::new(-p.x, -p.y)
}

/// The first 2-opt reversal that shortens the S-1 tour, every reversed leg flown the other
/// way along its heading; taken.
fn two_opt_legs(
    base: Point2,
    centres: &[Point2],
    geo: &ImagingLeg,
    order: &mut [usize],
    dirs: &mut [Point2],
) -> bool {
    let n = order.len();
    let (s, e) = legs(base, centres, geo, order, dirs);
    let (rs, re) = reversed_legs(centres, geo, order, dirs, &s, &e);
    // fwd[k]: links e[m] → s[m + 1] for m < k; rev[k]: links re[m + 1] → rs[m] for m < k.
    let mut fwd = vec![0.0; n + 2];
    let mut rev = vec![0.0; n + 2];
    for m in 0..=n {
        fwd[m + 1] = fwd[m] + d(e[m], s[m + 1]);
        rev[m + 1] = rev[m] + if m >= 1 { d(re[m + 1], rs[m]) } else { 0.0 };
    }
    for i in 1..=n {
        for j in i..=n {
            // Reverse ring positions i..=j: the inner links i..j flown backwards.
            let old = fwd[j + 1] - fwd[i - 1];
            let inner_rev = rev[j] - rev[i];
            let new = d(e[i - 1], rs[j]) + inner_rev + d(re[i], s[j + 1]);
            if new < old - EPS {
                order[i - 1..j].reverse();
                dirs[i - 1..j].reverse();
                for x in &mut dirs[i - 1..j] {
                    *x = neg(*x);
                }
                return true;
            }
        }
    }
    false
}

/// The first Or-opt relocation of a chain of up to [`CHAIN`] legs (headings kept; a lone leg
/// with the heading that suits its new neighbours) that shortens the S-1 tour; taken.
fn or_opt_legs(
    base: Point2,
    centres: &[Point2],
    geo: &ImagingLeg,
    order: &mut Vec<usize>,
    dirs: &mut Vec<Point2>,
) -> bool {
    let n = order.len();
    let (s, e) = legs(base, centres, geo, order, dirs);
    let (rs, re) = reversed_legs(centres, geo, order, dirs, &s, &e);
    // Links inside the chain at ring positions i..i + k, as flown and flown backwards.
    let fwd_inner = |i: usize, k: usize| (i..i + k - 1).map(|m| d(e[m], s[m + 1])).sum::<f64>();
    let rev_inner = |i: usize, k: usize| (i..i + k - 1).map(|m| d(re[m + 1], rs[m])).sum::<f64>();
    let reach = geo.reach();
    for k in 1..=CHAIN.min(n - 1) {
        for i in 1..=n + 1 - k {
            let saved = d(e[i - 1], s[i]) + d(e[i + k - 1], s[i + k]) - d(e[i - 1], s[i + k]);
            if saved <= EPS {
                continue;
            }
            let c = centres[order[i - 1]];
            for j in 0..=n {
                if j + 1 >= i && j < i + k {
                    continue;
                }
                let (a, b) = (e[j], s[j + 1]);
                let ab = d(a, b);
                let mut best = (d(a, s[i]) + d(e[i + k - 1], b) - ab, None, false);
                // The chain the other way round, every leg flown backwards.
                let rev =
                    d(a, rs[i + k - 1]) + rev_inner(i, k) + d(re[i], b) - ab - fwd_inner(i, k);
                if rev < best.0 {
                    best = (rev, None, true);
                }
                if k == 1 && best.0 >= saved - EPS {
                    let lower = d(a, c) + d(c, b) - 2.0 * reach - ab;
                    if lower < saved - EPS
                        && let Some(h) = sensors::best_heading(a, b, c, geo, dirs[i - 1])
                    {
                        let (hs, _, he) = geo.ends(c, h);
                        let cost = d(a, hs) + d(he, b) - ab;
                        if cost < best.0 {
                            best = (cost, Some(h), false);
                        }
                    }
                }
                if best.0 < saved - EPS {
                    let chain_o: Vec<usize> = order[i - 1..i - 1 + k].to_vec();
                    let mut chain_d: Vec<Point2> = dirs[i - 1..i - 1 + k].to_vec();
                    let mut chain_o = chain_o;
                    if let Some(h) = best.1 {
                        chain_d[0] = h;
                    }
                    if best.2 {
                        chain_o.reverse();
                        chain_d.reverse();
                        for x in &mut chain_d {
                            *x = neg(*x);
                        }
                    }
                    relocate(order, i - 1, k, j, &chain_o);
                    relocate(dirs, i - 1, k, j, &chain_d);
                    return true;
                }
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::exposure::path_length;
    use crate::scenario::{Side, Target};

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Clustered targets like a scenario's subgroups: a few centres, targets within 12 km.
    fn targets(seed: u64, n: usize) -> Vec<Target> {
        let mut s = seed;
        let centres: Vec<Point2> = (0..4)
            .map(|_| Point2::new(300.0 * lcg(&mut s), 300.0 * lcg(&mut s) + 100.0))
            .collect();
        (0..n)
            .map(|i| {
                let c = centres[i % centres.len()];
                Target {
                    name: format!("T{i}"),
                    position: Point2::new(
                        c.x + 24.0 * lcg(&mut s) - 12.0,
                        c.y + 24.0 * lcg(&mut s) - 12.0,
                    ),
                }
            })
            .collect()
    }

    /// The closed tour through `pts` from `base`, summed here from the points.
    fn through(base: Point2, pts: &[Point2]) -> f64 {
        let mut len = 0.0;
        let mut at = base;
        for p in pts {
            len += ((p.x - at.x).powi(2) + (p.y - at.y).powi(2)).sqrt();
            at = *p;
        }
        len + ((base.x - at.x).powi(2) + (base.y - at.y).powi(2)).sqrt()
    }

    #[test]
    fn optical_pass_never_lengthens_and_its_length_is_its_touching_points() {
        let base = Point2::new(0.0, 0.0);
        let range = Km(7.5);
        let aim = sensors::optical_aim(range);
        let mut shorter = 0;
        for seed in 1..=12 {
            let ts = targets(seed, 20 + 3 * seed as usize);
            let refs: Vec<&Target> = ts.iter().collect();
            let centres: Vec<Point2> = ts.iter().map(|t| t.position).collect();
            let before = path_length(&sensors::optical_route(base, &refs, range, "S-2").path).0;
            let (order, touch) = optical(base, &centres, aim);
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..ts.len()).collect::<Vec<_>>(), "a permutation");
            let picked: Vec<&Target> = order.iter().map(|&i| refs[i]).collect();
            let route = sensors::optical_route_through(base, &picked, range, "S-2", &touch);
            let after = path_length(&route.path).0;
            assert!(after <= before + 1e-9, "seed {seed}: {after} over {before}");
            if after < before - 1e-3 {
                shorter += 1;
            }
            // The path is the tour through the kept touching points, each on its own disc.
            let kept: Vec<Point2> = (0..ts.len())
                .filter(|&k| touch.kept[k])
                .map(|k| touch.pts[k])
                .collect();
            assert!((through(base, &kept) - after).abs() < 1e-9);
            for k in (0..ts.len()).filter(|&k| touch.kept[k]) {
                assert!(touch.pts[k].distance(picked[k].position).0 <= aim.0 + 1e-9);
            }
            // Every target is photographed: the path comes within range of it.
            for t in &ts {
                assert!(sensors::first_within(&route.path, t.position, range).is_some());
            }
            assert_eq!(route.observations.len(), ts.len());
        }
        assert!(
            shorter >= 6,
            "the pass shortened only {shorter} of 12 routes"
        );
    }

    #[test]
    fn side_looking_pass_never_lengthens_and_images_every_target() {
        let base = Point2::new(0.0, 0.0);
        let geo = ImagingLeg::new(Side::Right, Km(2.0), Km(1.0));
        let mut shorter = 0;
        for seed in 1..=12 {
            let ts = targets(100 + seed, 20 + 3 * seed as usize);
            let refs: Vec<&Target> = ts.iter().collect();
            let centres: Vec<Point2> = ts.iter().map(|t| t.position).collect();
            let before = path_length(
                &sensors::side_looking_route(base, &refs, Side::Right, Km(2.0), Km(1.0), "S-1")
                    .path,
            )
            .0;
            let (order, dirs) = side_looking(base, &centres, &geo);
            let picked: Vec<&Target> = order.iter().map(|&i| refs[i]).collect();
            let route = sensors::side_looking_along(base, &picked, &geo, &dirs, "S-1");
            let after = path_length(&route.path).0;
            assert!(after <= before + 1e-9, "seed {seed}: {after} over {before}");
            if after < before - 1e-3 {
                shorter += 1;
            }
            // The length is the legs and the links between them, recomputed from the headings.
            let mut ends = Vec::new();
            for (k, t) in picked.iter().enumerate() {
                let (s, _, e) = geo.ends(t.position, dirs[k]);
                assert!((s.distance(e).0 - 1.0).abs() < 1e-9);
                ends.push(s);
                ends.push(e);
            }
            assert!((through(base, &ends) - after).abs() < 1e-6);
            // Every target abeam on the right within the swath, at half the swath.
            for t in &ts {
                let (at, _) =
                    sensors::side_looking_sight(&route.path, t.position, Side::Right, Km(2.0))
                        .expect("imaged");
                assert!(at.distance(t.position).0 <= 2.0);
            }
        }
        assert!(
            shorter >= 6,
            "the pass shortened only {shorter} of 12 routes"
        );
    }

    #[test]
    fn the_same_targets_give_the_same_order() {
        let ts = targets(5, 40);
        let centres: Vec<Point2> = ts.iter().map(|t| t.position).collect();
        let base = Point2::new(0.0, 0.0);
        let a = optical(base, &centres, Km(7.4));
        let b = optical(base, &centres, Km(7.4));
        assert_eq!(a.0, b.0);
        assert_eq!(a.1.pts, b.1.pts);
        let geo = ImagingLeg::new(Side::Left, Km(2.0), Km(1.0));
        assert_eq!(
            side_looking(base, &centres, &geo),
            side_looking(base, &centres, &geo)
        );
    }
}
