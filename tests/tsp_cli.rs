//! `sortie tsp` as a user runs it: JSON out, clear errors with line numbers and exit code 2.

use std::process::Command;

fn sortie() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sortie"))
}

#[test]
fn json_reports_a_tour_with_one_based_ids() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/eil51.tsp");
    let out = sortie()
        .args(["tsp", file, "--json", "--seed", "3", "--iterations", "50"])
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["name"], "eil51");
    assert_eq!(v["n"], 51);
    let mut tour: Vec<u64> = v["tour"]
        .as_array()
        .expect("tour")
        .iter()
        .map(|x| x.as_u64().expect("id"))
        .collect();
    let length = v["length"].as_f64().expect("length");
    assert!((426.0..=426.0 * 1.01).contains(&length), "{length}");
    assert!(v["iterations"].as_u64().expect("iterations") <= 50);
    assert!(v["seconds"].as_f64().expect("seconds") >= 0.0);
    tour.sort_unstable();
    assert_eq!(tour, (1..=51).collect::<Vec<_>>());
}

#[test]
fn malformed_file_names_the_line_and_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bad.tsp");
    std::fs::write(
        &path,
        "NAME : bad\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n3 2 oops\nEOF\n",
    )
    .expect("write");
    let out = sortie().arg("tsp").arg(&path).output().expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.tsp") && err.contains("line 8"), "{err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn missing_file_exits_2() {
    let out = sortie()
        .args(["tsp", "/nonexistent/x.tsp"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
}

/// The stop reason is said in words an operator reads, and as a fixed word in --json.
#[test]
fn the_stop_reason_is_plain_words() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/eil51.tsp");
    let text = sortie()
        .args(["tsp", file, "--seed", "3", "--iterations", "400"])
        .output()
        .expect("runs");
    assert!(text.status.success());
    let line = String::from_utf8_lossy(&text.stdout);
    // 400 iterations are more than eil51 needs: the colony stops once 50 bring nothing shorter.
    assert!(
        line.contains("(stopped: no shorter tour in the last 50 iterations)"),
        "{line}"
    );
    assert!(!line.contains("Degenerated"), "{line}");
    let json = sortie()
        .args(["tsp", file, "--json", "--seed", "3", "--iterations", "5"])
        .output()
        .expect("runs");
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON");
    assert_eq!(v["stop"], "iteration-limit");
}

/// README's `sortie bench tsp DIR` names a folder of the repository, so it runs on a clone.
#[test]
fn the_readme_bench_tsp_folder_is_in_the_repository() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    let dirs: Vec<&str> = readme
        .match_indices("sortie bench tsp ")
        .filter_map(|(i, m)| readme[i + m.len()..].split([' ', '`', ')']).next())
        .collect();
    assert!(!dirs.is_empty(), "README gives no `sortie bench tsp DIR`");
    for dir in dirs {
        let optima = root.join(dir).join("optima.csv");
        let text = std::fs::read_to_string(&optima).unwrap_or_else(|e| {
            panic!(
                "README's `sortie bench tsp {dir}`: {}: {e}",
                optima.display()
            )
        });
        for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
            let name = line.split(',').next().expect("name");
            assert!(
                root.join(dir).join(format!("{name}.tsp")).is_file(),
                "{dir}: {name}.tsp"
            );
        }
    }
}
