//! The simulated autopilots' own test suite (pytest, in sitl/tests), run as part of the
//! project's tests so that one command runs everything. `sitl/run_tests.sh` provisions the
//! venv it needs.

use std::process::Command;

#[test]
fn mock_autopilot_test_suite_passes() {
    let root = env!("CARGO_MANIFEST_DIR");
    // The suite's temporary files (pytest's, the mocks', MAVSDK's) must all go once it ends.
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = Command::new("bash")
        .arg(format!("{root}/sitl/run_tests.sh"))
        .env("TMPDIR", tmp.path())
        .env_remove("SORTIE_KEEP_TMP")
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
    let left: Vec<_> = std::fs::read_dir(tmp.path())
        .expect("read the temporary directory")
        .map(|e| e.map(|e| e.file_name()))
        .collect::<Result<_, _>>()
        .expect("entries");
    assert!(left.is_empty(), "the suite left {left:?} in its TMPDIR");
    println!("{}", text.lines().last().unwrap_or_default());
}
