//! The route engine on real TSPLIB instances: optimal tours on the classic small ones, lengths
//! checked by an independent computation from the file's coordinates.

use sortie::formats::tsplib;
use sortie::plan::aco::{self, Params, Shape};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Coordinates read straight from the file, with no project code.
fn coords(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            match (f.len(), f.first().and_then(|s| s.parse::<usize>().ok())) {
                (3, Some(_)) => Some((f[1].parse().ok()?, f[2].parse().ok()?)),
                _ => None,
            }
        })
        .collect()
}

/// EUC_2D by TSPLIB's definition, computed here.
fn euc2d_length(p: &[(f64, f64)], tour: &[usize]) -> f64 {
    (0..tour.len())
        .map(|i| {
            let (a, b) = (p[tour[i]], p[tour[(i + 1) % tour.len()]]);
            (((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() + 0.5).floor()
        })
        .sum()
}

fn solve_file(name: &str, optimum: f64) {
    let text = std::fs::read_to_string(data(name)).expect("test data present in tests/data");
    let inst = tsplib::parse(&text).expect("valid TSPLIB");
    let sol = aco::solve(&inst, Shape::Closed, &Params::default(), &|| false).expect("solves");
    let mut sorted = sol.order.clone();
    sorted.sort_unstable();
    assert_eq!(
        sorted,
        (0..inst.dimension).collect::<Vec<_>>(),
        "not a permutation"
    );
    let p = coords(&text);
    assert_eq!(p.len(), inst.dimension);
    assert_eq!(euc2d_length(&p, &sol.order), sol.cost);
    assert_eq!(sol.cost, optimum, "{name}: not the optimum");
}

#[test]
fn eil51_to_its_optimum() {
    solve_file("eil51.tsp", 426.0);
}

#[test]
fn berlin52_to_its_optimum() {
    solve_file("berlin52.tsp", 7542.0);
}

#[test]
fn same_seed_same_tour_on_berlin52() {
    let text = std::fs::read_to_string(data("berlin52.tsp")).expect("test data");
    let inst = tsplib::parse(&text).expect("valid TSPLIB");
    let p = |seed| Params {
        seed,
        iterations: 30,
        stall_limit: None,
        ..Params::default()
    };
    let a = aco::solve(&inst, Shape::Closed, &p(9), &|| false).expect("solves");
    let b = aco::solve(&inst, Shape::Closed, &p(9), &|| false).expect("solves");
    assert_eq!(a.order, b.order);
}

#[test]
fn path_between_two_cities_of_eil51_keeps_its_ends() {
    let text = std::fs::read_to_string(data("eil51.tsp")).expect("test data");
    let inst = tsplib::parse(&text).expect("valid TSPLIB");
    let shape = Shape::Path { start: 7, end: 30 };
    let sol = aco::solve(&inst, shape, &Params::default(), &|| false).expect("solves");
    assert_eq!((sol.order[0], sol.order[50]), (7, 30));
    let p = coords(&text);
    let open: f64 = sol
        .order
        .windows(2)
        .map(|w| {
            let (a, b) = (p[w[0]], p[w[1]]);
            (((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() + 0.5).floor()
        })
        .sum();
    assert_eq!(open, sol.cost);
    // Closing the path with the edge 30 → 7 makes a tour, so it cannot beat 426 − d(7, 30);
    // a good path comes within a few per cent of that bound.
    let (a, b) = (p[7], p[30]);
    let closing = (((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() + 0.5).floor();
    assert!(
        sol.cost >= 426.0 - closing,
        "{} beats the optimum",
        sol.cost
    );
    assert!(sol.cost <= 1.03 * (426.0 - closing), "{}", sol.cost);
}

/// Every instance of the benchmark set (bench/tsplib) parses with the size optima.csv gives.
#[test]
fn benchmark_instances_parse() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bench/tsplib");
    let csv = std::fs::read_to_string(dir.join("optima.csv")).expect("bench/tsplib/optima.csv");
    assert_eq!(csv.lines().count(), 9, "eight instances and a header");
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let text = std::fs::read_to_string(dir.join(format!("{}.tsp", f[0]))).expect("listed file");
        let inst = tsplib::parse(&text).expect("valid TSPLIB");
        assert_eq!(inst.dimension.to_string(), f[1], "{}", f[0]);
    }
}
