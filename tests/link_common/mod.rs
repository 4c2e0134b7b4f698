//! What the tests that fly missions onto simulated vehicles share: the sitl venv, free UDP
//! ports, running `sortie`, and a plan to fly.
#![allow(dead_code)]

use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use serde_json::Value;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// The longest any one `sortie` run in these tests may take.
pub const LIMIT: Duration = Duration::from_secs(60);

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Provision sitl/.venv once per test binary.
pub fn setup() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        let ok = Command::new("bash")
            .arg(root().join("sitl/setup.sh"))
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "sitl/setup.sh failed");
    });
}

/// A free UDP port for one mock, bound and released here and bound again a moment later by the
/// mock or by sortie. Not from the kernel's ephemeral range (32768-60999): a port the kernel
/// handed out for port 0 and got back is the next it may hand to another socket bound to port
/// 0 (another test's, or a mock's own sending socket), and in CI two vehicles of one fleet
/// were once given the same port so. Below that range, a counter shared by this process's
/// tests hands each port out once, and the start depends on the process id so that two test
/// processes rarely meet; a port someone else holds is skipped.
pub fn free_port() -> u16 {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    const FIRST: u32 = 20_000;
    const SPAN: u32 = 12_000;
    let start = std::process::id() % 1_200 * 10;
    loop {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let port = u16::try_from(FIRST + (start + n) % SPAN).expect("below 32768");
        if std::net::UdpSocket::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
}

/// A sitl Python process (mock, MAVSDK vehicle, relay), stopped with SIGTERM (so it writes its
/// record) when dropped.
pub struct Proc {
    child: Child,
}

impl Proc {
    /// Run `sitl/.venv/bin/python ARGS` and wait until it has written `ready`.
    pub fn start<S: AsRef<OsStr> + std::fmt::Debug>(args: &[S], ready: &Path) -> Proc {
        let child = Command::new(root().join("sitl/.venv/bin/python"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start");
        let t0 = Instant::now();
        while !ready.exists() {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "{args:?} never became ready"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        Proc { child }
    }

    /// Send a signal by name (`USR1`: the mock writes its dump).
    pub fn signal(&self, name: &str) {
        let _ = Command::new("kill")
            .args([&format!("-{name}"), &self.child.id().to_string()])
            .stderr(Stdio::null())
            .status();
    }

    /// SIGTERM, and SIGKILL if it has not ended within 10 s.
    pub fn stop(&mut self) {
        if let Ok(Some(_)) = self.child.try_wait() {
            return;
        }
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .stderr(Stdio::null())
            .status();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.stop();
        let _ = self.child.wait();
    }
}

pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
    pub seconds: f64,
}

/// Run `sortie ARGS`, killed after `limit`.
pub fn sortie(args: &[&str], limit: Duration) -> Run {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run sortie");
    loop {
        if let Ok(Some(_)) = child.try_wait() {
            break;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("sortie {args:?} ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.wait_with_output().expect("output");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// A plan of `scenario` (a file of missions/) in a fresh directory: the directory and each
/// sortie's id and mission as its `.waypoints` file holds it.
pub fn planned(scenario: &str) -> (tempfile::TempDir, Vec<(String, Vec<MISSION_ITEM_INT_DATA>)>) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("plan");
    let sc = root().join("missions").join(scenario);
    let run = sortie(
        &["plan", sc.to_str().unwrap(), "--out", d.to_str().unwrap()],
        LIMIT,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("plan.json")).unwrap()).unwrap();
    let sorties = plan["sorties"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let id = s["id"].as_str().unwrap().to_owned();
            let text = std::fs::read_to_string(d.join(format!("{id}.waypoints"))).unwrap();
            (id, sortie::formats::wpl::parse(&text).unwrap())
        })
        .collect();
    (dir, sorties)
}

/// The `cargo run --release -- ...` lines of README.md's `sh` blocks, in order, a line ending in
/// `\\` joined with the next, comments dropped.
/// A README command (`cargo run --release -- ARGS`) as the binary's arguments, its output
/// folder `out/paper` moved to `out`.
pub fn readme_args(command: &str, out: &std::path::Path) -> Vec<String> {
    command
        .trim_start_matches("cargo run --release -- ")
        .split_whitespace()
        .map(|a| {
            if a == "out/paper" {
                out.display().to_string()
            } else {
                a.to_owned()
            }
        })
        .collect()
}

pub fn readme_commands(readme: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_block = false;
    let mut pending = String::new();
    for line in readme.lines() {
        if line.starts_with("```sh") {
            in_block = true;
            continue;
        }
        if line.starts_with("```") {
            in_block = false;
            continue;
        }
        if !in_block {
            continue;
        }
        let line = line.split('#').next().unwrap_or("").trim();
        if let Some(head) = line.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        let full = format!("{pending}{line}");
        pending.clear();
        if full.starts_with("cargo run --release -- ") {
            out.push(full);
        }
    }
    out
}
