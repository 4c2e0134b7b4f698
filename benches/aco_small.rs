//! How much a route-engine call costs the planner: the small instances it solves many times
//! (random points in a 100 km square), default parameters, closed tours and fixed-end paths.
//! Prints a table; run with `cargo bench --bench aco_small`.

use sortie::plan::aco::{self, DenseCosts, Params, Shape};
use std::time::Instant;

fn points(n: usize, seed: u64) -> Vec<(f64, f64)> {
    // A small LCG is enough to scatter points; the engine's own randomness is seeded apart.
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * 100.0
    };
    (0..n).map(|_| (next(), next())).collect()
}

fn main() {
    let seeds = 10;
    println!("| n | shape | solves | median ms | max ms | iterations (mean) | stop |");
    println!("|---|---|---|---|---|---|---|");
    for n in [3, 8, 12, 13, 20, 30, 50, 75, 100] {
        for path in [false, true] {
            let mut ms = Vec::new();
            let mut iters = 0;
            let mut reason = None;
            for seed in 0..seeds {
                let p = points(n, seed);
                let c = DenseCosts::from_fn(n, |i, j| {
                    ((p[i].0 - p[j].0).powi(2) + (p[i].1 - p[j].1).powi(2)).sqrt()
                });
                let shape = if path {
                    Shape::Path {
                        start: 0,
                        end: n - 1,
                    }
                } else {
                    Shape::Closed
                };
                let t = Instant::now();
                let Ok(s) = aco::solve(&c, shape, &Params::default(), &|| false) else {
                    eprintln!("n = {n}: solve failed");
                    return;
                };
                ms.push(t.elapsed().as_secs_f64() * 1e3);
                iters += s.iterations;
                reason = Some(s.reason);
            }
            ms.sort_by(f64::total_cmp);
            println!(
                "| {n} | {} | {seeds} | {:.2} | {:.2} | {:.0} | {} |",
                if path { "path" } else { "closed" },
                ms[ms.len() / 2],
                ms[ms.len() - 1],
                iters as f64 / seeds as f64,
                reason
                    .map_or(String::new(), |r| format!("{r:?}"))
                    .trim_matches('"')
            );
        }
    }
}
