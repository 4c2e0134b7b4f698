//! The download machine (what `--verify` and `sortie download` run) on the in-memory link of
//! `sortie::link::sim`, on simulated time: median and worst time and requests sent per item
//! over seeds, per link. The download's counterpart of `upload_sim`.
//!
//!     cargo run --release --example download_sim [ITEMS [SEEDS]]

use sortie::link::sim::{self, LinkModel};
use std::time::Duration;

mod common;

fn main() {
    let (n, seeds) = common::items_and_seeds("download_sim");
    let lossy = |loss| LinkModel {
        loss,
        ..Default::default()
    };

    let links = [
        ("lossless", LinkModel::default()),
        ("5% loss", lossy(0.05)),
        ("20% loss", lossy(0.2)),
        (
            "20% loss, 10% dup, 0.2 ms jitter",
            LinkModel {
                duplicate: 0.1,
                jitter: Duration::from_micros(200),
                ..lossy(0.2)
            },
        ),
        (
            "0.2 ms jitter",
            LinkModel {
                jitter: Duration::from_micros(200),
                ..Default::default()
            },
        ),
        ("loopback-like", LinkModel::loopback_like(0.0)),
        ("loopback-like, 20% loss", LinkModel::loopback_like(0.2)),
        ("mock-like", LinkModel::mock_like(0.0)),
        ("mock-like, 20% loss", LinkModel::mock_like(0.2)),
    ];
    println!("{n} items, {seeds} seeds, latency 0.3 ms each way unless said");
    println!("| link | median s | max s | requests / item | failed |");
    println!("|---|---|---|---|---|");
    for (name, link) in links {
        let mut times = Vec::new();
        let mut requests = 0usize;
        let mut failed = 0;
        for seed in 0..seeds {
            let run = sim::download_mission(n, link, seed, Duration::from_secs(600));
            requests += run.requests_sent();
            match run.result {
                Ok(items) if items.len() == n => times.push(run.elapsed.as_secs_f64()),
                _ => failed += 1,
            }
        }
        times.sort_by(f64::total_cmp);
        let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
        let max = times.last().copied().unwrap_or(f64::NAN);
        let per_item = requests as f64 / (n as f64 * seeds as f64);
        println!("| {name} | {median:.3} | {max:.3} | {per_item:.2} | {failed} |");
    }
}
