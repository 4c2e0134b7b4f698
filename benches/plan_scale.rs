//! Scale benchmark of `sortie plan` (not a test): plans generated scenarios of 100, 1 000 and
//! 10 000 targets and the paper scenario, and prints wall time and peak memory per case.
//!
//! `cargo bench --bench plan_scale [-- SIZES]` (e.g. `-- paper 100 1000`). Each case runs in a
//! fresh child process (this binary, re-executed) so that its peak resident memory (VmHWM) is
//! its own. Times include loading the scenario (paper) or generating it (others, reported
//! apart), planning, and writing plan.json and report.md. The paper case is also timed end to
//! end through the `sortie plan` binary. Targets (from the issue): the paper under 1 s
//! including files; 10 000 targets with 200 airframes under 60 s and 1 GiB.

use sortie::plan::{PlanOptions, plan};
use sortie::scenario::generate::{GenerateParams, generate};
use std::process::Command;
use std::time::Instant;

fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// One case, in this process; prints a tab-separated result line.
fn one(case: &str) {
    let t0 = Instant::now();
    let scenario = if case == "paper" {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml");
        match sortie::scenario::load(&path) {
            Ok(s) => s,
            Err(e) => {
                println!("ERR\t{e}");
                return;
            }
        }
    } else {
        let n: usize = case.parse().unwrap_or(100);
        match generate(&GenerateParams::for_targets(n, 1)) {
            Ok(s) => s,
            Err(e) => {
                println!("ERR\t{e}");
                return;
            }
        }
    };
    let t_input = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let result = plan(&scenario, &PlanOptions::default(), &|_| {}, &|| false);
    let t_plan = t1.elapsed().as_secs_f64();
    let p = match result {
        Ok(p) => p,
        Err(e) => {
            println!("ERR\t{e}");
            return;
        }
    };
    let t2 = Instant::now();
    let dir = std::env::temp_dir().join(format!("sortie-bench-{}", std::process::id()));
    let written = std::fs::create_dir_all(&dir)
        .and_then(|_| {
            std::fs::write(
                dir.join("plan.json"),
                serde_json::to_vec_pretty(&p).unwrap_or_default(),
            )
        })
        .and_then(|_| std::fs::write(dir.join("report.md"), sortie::formats::report::render(&p)));
    let t_files = t2.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&dir).ok();
    if let Err(e) = written {
        println!("ERR\t{e}");
        return;
    }
    let fy1: u32 = scenario.fleet_size("FY-1");
    println!(
        "OK\t{}\t{}\t{}\t{fy1}\t{}\t{}\t{:.1}\t{:.3}\t{:.3}\t{:.3}\t{:.1}",
        scenario.target_count(),
        scenario.groups.len(),
        scenario.bases.len(),
        p.clusters.len(),
        p.sorties.len(),
        p.totals.distance_km.0,
        t_input,
        t_plan,
        t_files,
        peak_rss_mib().unwrap_or(f64::NAN)
    );
}

fn main() {
    if let Ok(case) = std::env::var("SORTIE_BENCH_CASE") {
        one(&case);
        return;
    }
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let cases: Vec<String> = if args.is_empty() {
        ["paper", "100", "1000", "10000"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        args
    };
    let me = std::env::current_exe().unwrap_or_default();
    println!(
        "| case | targets | groups | bases | FY-1 | target groups (all sensors) | sorties | km | input s | plan s | files s | total s | peak MiB |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for case in &cases {
        let out = Command::new(&me).env("SORTIE_BENCH_CASE", case).output();
        let text = out
            .as_ref()
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .unwrap_or_default();
        let line = text
            .lines()
            .find(|l| l.starts_with("OK") || l.starts_with("ERR"));
        match line.map(|l| l.split('\t').collect::<Vec<_>>()) {
            Some(f) if f[0] == "OK" && f.len() == 12 => {
                let total: f64 = f[8].parse::<f64>().unwrap_or(0.0)
                    + f[9].parse::<f64>().unwrap_or(0.0)
                    + f[10].parse::<f64>().unwrap_or(0.0);
                println!(
                    "| {case} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {total:.3} | {} |",
                    f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9], f[10], f[11]
                );
            }
            other => println!("| {case} | failed: {:?} |", other.map(|f| f.join(" "))),
        }
    }
    // The paper end to end through the binary, files included.
    let bin = env!("CARGO_BIN_EXE_sortie");
    let dir = std::env::temp_dir().join(format!("sortie-bench-bin-{}", std::process::id()));
    let scenario = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml");
    let t = Instant::now();
    let ok = Command::new(bin)
        .arg("plan")
        .arg(&scenario)
        .arg("--out")
        .arg(&dir)
        .arg("--quiet")
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    println!(
        "\n`sortie plan missions/paper.toml --out DIR` end to end: {:.3} s ({})",
        t.elapsed().as_secs_f64(),
        if ok { "ok" } else { "FAILED" }
    );
    std::fs::remove_dir_all(&dir).ok();
}
