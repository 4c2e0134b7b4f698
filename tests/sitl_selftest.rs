//! The simulated autopilots' own test suite (pytest, in sitl/tests), run as part of the
//! project's tests so that one command runs everything. `sitl/run_tests.sh` provisions the
//! venv it needs.

use std::process::Command;

#[test]
fn mock_autopilot_test_suite_passes() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new("bash")
        .arg(format!("{root}/sitl/run_tests.sh"))
        .current_dir(root)
        .output()
        .expect("bash runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "sitl tests failed:\n{text}");
    assert!(
        text.contains(" passed"),
        "pytest reported no passing tests:\n{text}"
    );
    println!("{}", text.lines().last().unwrap_or_default());
}
