//! sortie builds on Linux, macOS and Windows: the only dependencies under a
//! `[target.'cfg(..)'.dependencies]` table are the platform-specific ones the code uses behind
//! the same `cfg` with a portable fallback. A crate the code uses everywhere (toml, tracing...)
//! slipping into such a table builds on Linux and nowhere else; this catches it.

use std::process::Command;

/// Platform-specific dependencies, each used only behind its `cfg`: `nix` for the transfer's
/// timerfd (src/link/timer.rs falls back to tokio's timer elsewhere).
const PLATFORM_ONLY: [(&str, &str); 1] = [("nix", "cfg(target_os = \"linux\")")];

/// `cargo metadata` of this package (offline: what the build resolved), with `extra` flags.
fn metadata(extra: &[&str]) -> serde_json::Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--offline", "--format-version", "1"])
        .args(extra)
        .arg("--manifest-path")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("metadata JSON")
}

#[test]
fn every_dependency_but_the_platform_specific_ones_is_on_every_platform() {
    let meta = metadata(&["--no-deps"]);
    let package = meta["packages"]
        .as_array()
        .and_then(|p| p.iter().find(|p| p["name"] == "sortie"))
        .expect("the sortie package");
    let deps = package["dependencies"].as_array().expect("dependencies");
    let mut unconditional = Vec::new();
    let mut wrong = Vec::new();
    for d in deps.iter().filter(|d| d["kind"].is_null()) {
        let name = d["name"].as_str().expect("name");
        let target = d["target"].as_str();
        match (target, PLATFORM_ONLY.iter().find(|(n, _)| *n == name)) {
            (None, None) => unconditional.push(name),
            (Some(t), Some((_, want))) if t == *want => {}
            (t, _) => wrong.push(format!("{name}: target {t:?}")),
        }
    }
    assert!(
        wrong.is_empty(),
        "dependencies under the wrong target table:\n  {}",
        wrong.join("\n  ")
    );
    // The crates the issue found missing off Linux, and the rest the code uses everywhere.
    for name in [
        "toml",
        "tracing",
        "tracing-subscriber",
        "tokio",
        "mavlink",
        "serde",
    ] {
        assert!(
            unconditional.contains(&name),
            "{name} is not an unconditional dependency: {unconditional:?}"
        );
    }
}

/// "1.89" or "1.89.0" as (1, 89, 0).
fn version(v: &str) -> (u32, u32, u32) {
    let mut parts = v.split('.').map(|p| p.parse::<u32>().unwrap_or(0));
    let mut next = || parts.next().unwrap_or(0);
    (next(), next(), next())
}

#[test]
fn no_dependency_needs_a_newer_rust_than_the_one_cargo_toml_promises() {
    // The toolchain this machine has is newer than `rust-version`, so a build here cannot show
    // that the promise holds: clippy holds the code to it (incompatible_msrv), and this holds
    // every crate the build resolves, on every target, to it.
    let meta = metadata(&["--locked"]);
    let resolved: std::collections::HashSet<&str> = meta["resolve"]["nodes"]
        .as_array()
        .expect("resolve nodes")
        .iter()
        .filter_map(|n| n["id"].as_str())
        .collect();
    let packages = meta["packages"].as_array().expect("packages");
    let ours = packages
        .iter()
        .find(|p| p["name"] == "sortie")
        .and_then(|p| p["rust_version"].as_str())
        .expect("sortie states a rust-version");
    let newer: Vec<String> = packages
        .iter()
        .filter(|p| p["id"].as_str().is_some_and(|id| resolved.contains(id)))
        .filter_map(|p| {
            let v = p["rust_version"].as_str()?;
            (version(v) > version(ours))
                .then(|| format!("{} {} needs {v}", p["name"], p["version"]))
        })
        .collect();
    assert!(
        newer.is_empty(),
        "rust-version {ours} in Cargo.toml, but: {newer:?}"
    );
    assert!(resolved.len() > 50, "{} crates resolved", resolved.len());
}
