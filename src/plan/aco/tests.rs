//! The engine's contract: valid orders, exact lengths, optimal on what can be checked,
//! endpoints kept, deterministic, no panics on odd input.

use super::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_points(n: usize, seed: u64) -> Vec<(f64, f64)> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| (r.random::<f64>() * 100.0, r.random::<f64>() * 100.0))
        .collect()
}

fn euclid(p: &[(f64, f64)]) -> DenseCosts {
    DenseCosts::from_fn(p.len(), |i, j| {
        ((p[i].0 - p[j].0).powi(2) + (p[i].1 - p[j].1).powi(2)).sqrt()
    })
}

fn never() -> bool {
    false
}

/// Independent length: straight from the matrix, no engine code.
fn length(c: &DenseCosts, shape: Shape, order: &[usize]) -> f64 {
    let mut s = 0.0;
    for w in order.windows(2) {
        s += c.data[w[0] * c.n + w[1]];
    }
    if shape == Shape::Closed && order.len() > 1 {
        s += c.data[order[order.len() - 1] * c.n + order[0]];
    }
    s
}

fn assert_valid(c: &DenseCosts, shape: Shape, sol: &Solution) {
    let n = c.n;
    let mut seen = sol.order.clone();
    seen.sort_unstable();
    assert_eq!(seen, (0..n).collect::<Vec<_>>(), "not a permutation");
    match shape {
        Shape::Closed => assert!(n == 0 || sol.order[0] == 0),
        Shape::Path { start, end } => {
            assert_eq!(sol.order[0], start);
            assert_eq!(sol.order[n - 1], end);
        }
    }
    let l = length(c, shape, &sol.order);
    assert!(
        (l - sol.cost).abs() < 1e-9 * l.max(1.0),
        "{l} vs {}",
        sol.cost
    );
}

/// Brute force over all orders (n ≤ 8).
fn brute(c: &DenseCosts, shape: Shape) -> f64 {
    let n = c.n;
    let (first, last) = match shape {
        Shape::Closed => (0, None),
        Shape::Path { start, end } => (start, Some(end)),
    };
    let mut mid: Vec<usize> = (0..n).filter(|&v| v != first && Some(v) != last).collect();
    let mut best = f64::INFINITY;
    permute(&mut mid, 0, &mut |m| {
        let mut o = vec![first];
        o.extend_from_slice(m);
        o.extend(last);
        best = best.min(length(c, shape, &o));
    });
    best
}

fn permute(v: &mut Vec<usize>, k: usize, f: &mut dyn FnMut(&[usize])) {
    if k == v.len() {
        f(v);
        return;
    }
    for i in k..v.len() {
        v.swap(k, i);
        permute(v, k + 1, f);
        v.swap(k, i);
    }
}

fn asymmetric(n: usize, seed: u64) -> DenseCosts {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let m: Vec<f64> = (0..n * n).map(|_| 1.0 + r.random::<f64>() * 50.0).collect();
    DenseCosts::from_fn(n, |i, j| m[i * n + j])
}

#[test]
fn exact_solver_agrees_with_brute_force_even_asymmetric() {
    for seed in 0..6 {
        let c = asymmetric(8, seed);
        for shape in [Shape::Closed, Shape::Path { start: 2, end: 5 }] {
            let sol = solve(&c, shape, &Params::default(), &never).unwrap();
            assert_valid(&c, shape, &sol);
            assert_eq!(sol.reason, StopReason::Exact);
            assert!((sol.cost - brute(&c, shape)).abs() < 1e-9);
        }
    }
}

#[test]
fn tiny_instances() {
    let empty = DenseCosts::from_fn(0, |_, _| 0.0);
    let s = solve(&empty, Shape::Closed, &Params::default(), &never).unwrap();
    assert!(s.order.is_empty() && s.cost == 0.0);
    let one = DenseCosts::from_fn(1, |_, _| 0.0);
    let s = solve(
        &one,
        Shape::Path { start: 0, end: 0 },
        &Params::default(),
        &never,
    )
    .unwrap();
    assert_eq!(s.order, vec![0]);
    // "0", not "-0", in reports.
    assert!(s.cost == 0.0 && s.cost.is_sign_positive());
    let p = random_points(3, 9);
    let c = euclid(&p);
    for shape in [Shape::Closed, Shape::Path { start: 2, end: 0 }] {
        let s = solve(&c, shape, &Params::default(), &never).unwrap();
        assert_valid(&c, shape, &s);
    }
    let two = euclid(&random_points(2, 1));
    let s = solve(
        &two,
        Shape::Path { start: 1, end: 0 },
        &Params::default(),
        &never,
    )
    .unwrap();
    assert_eq!(s.order, vec![1, 0]);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let c = euclid(&random_points(20, 3));
    let p = Params::default();
    assert_eq!(
        solve(&c, Shape::Path { start: 0, end: 20 }, &p, &never),
        Err(AcoError::BadEndpoint(20, 20))
    );
    assert_eq!(
        solve(&c, Shape::Path { start: 4, end: 4 }, &p, &never),
        Err(AcoError::DegeneratePath(20))
    );
    let nan = DenseCosts::from_fn(20, |i, j| if i == 3 && j == 7 { f64::NAN } else { 1.0 });
    assert!(matches!(
        solve(&nan, Shape::Closed, &p, &never),
        Err(AcoError::BadCost { from: 3, to: 7, .. })
    ));
    // A callback, not a matrix: the check must come before anything n²-sized is built.
    struct Big;
    impl Costs for Big {
        fn len(&self) -> usize {
            MAX_DENSE_NODES + 1
        }
        fn cost(&self, _: usize, _: usize) -> f64 {
            1.0
        }
    }
    assert_eq!(
        solve(&Big, Shape::Closed, &Params::paper(), &never),
        Err(AcoError::TooLargeForDense(MAX_DENSE_NODES + 1))
    );
    let none = Params {
        ants: 0,
        ..Params::default()
    };
    assert_eq!(
        solve(&c, Shape::Closed, &none, &never),
        Err(AcoError::NoAnts)
    );
}

#[test]
fn colony_finds_the_exact_optimum_on_small_random_instances() {
    // 13 nodes: one more than `solve` hands to the exact solver, few enough for the DP here.
    for seed in 0..4 {
        let c = euclid(&random_points(13, 100 + seed));
        for shape in [Shape::Closed, Shape::Path { start: 3, end: 9 }] {
            let colony = solve(&c, shape, &Params::default(), &never).unwrap();
            assert_ne!(colony.reason, StopReason::Exact);
            assert_valid(&c, shape, &colony);
            let exact = exact::solve(&c, shape);
            let best = length(&c, shape, &exact);
            assert!(
                (colony.cost - best).abs() < 1e-9,
                "seed {seed}: {} vs {best}",
                colony.cost
            );
        }
    }
}

#[test]
fn every_variant_and_construction_gives_valid_orders() {
    let c = euclid(&random_points(60, 7));
    let shapes = [Shape::Closed, Shape::Path { start: 10, end: 41 }];
    for variant in [
        Variant::PaperFuzzy,
        Variant::Plain,
        Variant::Mmas,
        Variant::FuzzyMmas,
    ] {
        for construction in [
            Construction::Paper,
            Construction::Candidates,
            Construction::Focused { new_edges: 8 },
        ] {
            for local_search in [true, false] {
                for shape in shapes {
                    let p = Params {
                        variant,
                        construction,
                        local_search,
                        iterations: 15,
                        ants: 8,
                        ..Params::default()
                    };
                    let s = solve(&c, shape, &p, &never).unwrap();
                    assert_valid(&c, shape, &s);
                }
            }
        }
    }
}

#[test]
fn local_search_beats_the_bare_colony() {
    let c = euclid(&random_points(80, 11));
    let base = Params {
        iterations: 30,
        ..Params::default()
    };
    let with = solve(&c, Shape::Closed, &base, &never).unwrap();
    let without = solve(
        &c,
        Shape::Closed,
        &Params {
            local_search: false,
            ..base
        },
        &never,
    )
    .unwrap();
    assert!(
        with.cost < without.cost,
        "{} vs {}",
        with.cost,
        without.cost
    );
}

#[test]
fn asymmetric_costs_give_exact_lengths() {
    let c = asymmetric(40, 5);
    assert!(!c.is_symmetric());
    for shape in [Shape::Closed, Shape::Path { start: 0, end: 39 }] {
        let s = solve(&c, shape, &Params::default(), &never).unwrap();
        assert_valid(&c, shape, &s);
        // Direction-keeping Or-opt on top of the colony helps.
        let bare = Params {
            local_search: false,
            ..Params::default()
        };
        let b = solve(&c, shape, &bare, &never).unwrap();
        assert_valid(&c, shape, &b);
        assert!(s.cost < b.cost, "{} vs {}", s.cost, b.cost);
    }
}

#[test]
fn colony_solves_small_asymmetric_instances_exactly() {
    for (seed, shape) in [
        Shape::Path { start: 0, end: 12 },
        Shape::Closed,
        Shape::Path { start: 5, end: 2 },
    ]
    .into_iter()
    .enumerate()
    {
        let c = asymmetric(13, 60 + seed as u64);
        let s = solve(&c, shape, &Params::default(), &never).unwrap();
        assert_ne!(s.reason, StopReason::Exact);
        assert_valid(&c, shape, &s);
        let best = length(&c, shape, &exact::solve(&c, shape));
        assert!(s.cost <= best + 1e-9, "seed {seed}: {} vs {best}", s.cost);
    }
}

#[test]
fn same_seed_same_tour_whatever_the_thread_count() {
    let c = euclid(&random_points(120, 21));
    let p = |seed, threads| Params {
        seed,
        threads,
        iterations: 40,
        stall_limit: None,
        ..Params::default()
    };
    let a = solve(&c, Shape::Closed, &p(5, 2), &never).unwrap();
    let b = solve(&c, Shape::Closed, &p(5, 2), &never).unwrap();
    let one = solve(&c, Shape::Closed, &p(5, 1), &never).unwrap();
    assert_eq!(a, b);
    assert_eq!(a, one);
}

#[test]
fn stop_ends_the_search_with_a_valid_order() {
    let c = euclid(&random_points(50, 2));
    let s = solve(
        &c,
        Shape::Path { start: 1, end: 2 },
        &Params::default(),
        &|| true,
    )
    .unwrap();
    assert_eq!((s.reason, s.iterations), (StopReason::Stopped, 0));
    assert_valid(&c, Shape::Path { start: 1, end: 2 }, &s);
}

#[test]
fn fixed_endpoints_hold_under_local_search() {
    // Ends placed far apart in the middle of the cloud, so a free tour would not join them.
    for seed in 0..5 {
        let c = euclid(&random_points(70, 40 + seed));
        let shape = Shape::Path { start: 5, end: 6 };
        let s = solve(&c, shape, &Params::default(), &never).unwrap();
        assert_valid(&c, shape, &s);
    }
}
