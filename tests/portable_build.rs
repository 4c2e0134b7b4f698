//! sortie builds on Linux, macOS and Windows: the only dependencies under a
//! `[target.'cfg(..)'.dependencies]` table are the platform-specific ones the code uses behind
//! the same `cfg` with a portable fallback. A crate the code uses everywhere (toml, tracing...)
//! slipping into such a table builds on Linux and nowhere else; this catches it.

use std::process::Command;

/// Platform-specific dependencies, each used only behind its `cfg`: `nix` for the transfer's
/// timerfd (src/link/timer.rs falls back to tokio's timer elsewhere).
const PLATFORM_ONLY: [(&str, &str); 1] = [("nix", "cfg(target_os = \"linux\")")];

#[test]
fn every_dependency_but_the_platform_specific_ones_is_on_every_platform() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--no-deps",
            "--offline",
            "--format-version",
            "1",
        ])
        .arg("--manifest-path")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata JSON");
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
