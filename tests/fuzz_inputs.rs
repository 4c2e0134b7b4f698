//! Deterministic mutation fuzzing of every input file, through the real binary.
//!
//! Valid seeds (the paper scenario, the plan `sortie plan` writes from it, one of its
//! `.waypoints` and `.plan` missions, the paper fleet) are mutated the way a fuzzer and a user
//! would — bytes flipped, inserted, deleted, files cut short, lines duplicated or dropped,
//! numbers replaced by extremes, strings by control characters, very long or non-UTF-8 text,
//! keys dropped, items duplicated, types swapped — and each case is run through the command
//! that reads it. Every case must end in exit 0, 1 or 2 within a bound, panic-free; a refusal
//! must name the file and where in it; a failure must leave the directories as they were.
//!
//! Case `TARGET#N` is seeded by its target and N alone, so any failure reruns on its own:
//! `SORTIE_FUZZ_CASE=export#17 cargo test --release --test fuzz_inputs -- --nocapture` runs
//! that case, prints its files' location, command and output, and keeps its directory.
//! `SORTIE_FUZZ_SCALE=10` runs ten times the cases (the same first ones, then more); the
//! summary (cases per target, exit codes) shows with `-- --nocapture`.
//!
//! Flags too: one flag value of `plan`, `export`, `validate`, `upload` or `fly --dry-run` is
//! mutated per case (the other arguments work unmutated), and a case must end in exit 0, 1 or 2
//! within the bound, panic-free, refuse (exit 2) a value no flag of its kind takes, name the
//! flag when it refuses, and leave its directory as it was when it fails. Case `COMMAND#N`
//! reruns alone with `SORTIE_FUZZ_FLAG_CASE=fly#40`.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::net::UdpSocket;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A case that has not ended by then is taken for a hang: the slowest valid case (`plan`)
/// takes under a second.
const BOUND: Duration = Duration::from_secs(20);
const THREADS: usize = 2;
/// The mission of the paper plan that is mutated: its smallest, so that a case stays fast.
const MISSION: &str = "P06-FY-2-1-R1";

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Target {
    /// `sortie check SCENARIO`
    Check,
    /// `sortie plan SCENARIO --out DIR`
    Plan,
    /// `sortie validate DIR`, DIR's plan.json mutated
    ValidateDir,
    /// `sortie validate MISSION.waypoints`, beside the plan's plan.json
    ValidateWpl,
    /// `sortie validate MISSION.plan`, beside the plan's plan.json
    ValidateQgc,
    /// `sortie export PLAN.json --out DIR`
    Export,
    /// `sortie upload DIR --fleet FLEET --no-checks`, toward silent ports
    Upload,
}

impl Target {
    const ALL: [Target; 7] = [
        Target::Check,
        Target::Plan,
        Target::ValidateDir,
        Target::ValidateWpl,
        Target::ValidateQgc,
        Target::Export,
        Target::Upload,
    ];

    fn name(self) -> &'static str {
        match self {
            Target::Check => "check",
            Target::Plan => "plan",
            Target::ValidateDir => "validate-dir",
            Target::ValidateWpl => "validate-wpl",
            Target::ValidateQgc => "validate-qgc",
            Target::Export => "export",
            Target::Upload => "upload",
        }
    }

    /// Cases per run: the slower commands get fewer (plan ~0.3 s, export ~0.1 s, upload of a
    /// well-formed fleet the heartbeat wait).
    fn cases(self) -> usize {
        match self {
            Target::Check => 1200,
            Target::Plan => 40,
            Target::ValidateDir => 300,
            Target::ValidateWpl => 700,
            Target::ValidateQgc => 700,
            Target::Export => 120,
            Target::Upload => 300,
        }
    }

    fn syntax(self) -> Syntax {
        match self {
            Target::Check | Target::Plan | Target::Upload => Syntax::Toml,
            Target::ValidateDir | Target::ValidateQgc | Target::Export => Syntax::Json,
            Target::ValidateWpl => Syntax::Wpl,
        }
    }

    /// The file mutated, by its name in the case's directory.
    fn file(self) -> String {
        match self {
            Target::Check | Target::Plan => "scenario.toml".into(),
            Target::ValidateDir | Target::Export => "plan.json".into(),
            Target::ValidateWpl => format!("{MISSION}.waypoints"),
            Target::ValidateQgc => format!("{MISSION}.plan"),
            Target::Upload => "fleet.toml".into(),
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Syntax {
    Toml,
    Json,
    Wpl,
}

/// The valid inputs every mutation starts from.
struct Seeds {
    /// The paper plan, as `sortie plan` writes it; read by upload, never written.
    plan_dir: PathBuf,
    scenario: Vec<u8>,
    plan_json: Vec<u8>,
    waypoints: Vec<u8>,
    qgc: Vec<u8>,
    fleet: Vec<u8>,
    /// Bound and never read: the fleet's vehicles are sent to these ports, where no vehicle
    /// (a simulator of another test, say) can answer.
    _silent: Vec<UdpSocket>,
}

impl Seeds {
    fn make(root: &Path) -> Seeds {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
        let plan_dir = root.join("seed-plan");
        let run = Command::new(env!("CARGO_BIN_EXE_sortie"))
            .arg("plan")
            .arg(repo.join("missions/paper.toml"))
            .arg("--out")
            .arg(&plan_dir)
            .arg("--quiet")
            .output()
            .expect("sortie runs");
        assert!(
            run.status.success(),
            "the paper plan: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let read =
            |p: PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let silent: Vec<UdpSocket> = (0..4)
            .map(|_| UdpSocket::bind("127.0.0.1:0").expect("a local UDP port"))
            .collect();
        let mut fleet = String::from_utf8(read(repo.join("missions/paper-fleet.toml"))).unwrap();
        for (i, s) in silent.iter().enumerate() {
            let port = s.local_addr().unwrap().port();
            fleet = fleet.replace(
                &format!("udpin:127.0.0.1:{}", 14551 + i),
                &format!("udpout:127.0.0.1:{port}"),
            );
        }
        assert!(!fleet.contains("udpin"), "every vehicle gets a silent port");
        Seeds {
            scenario: read(repo.join("missions/paper.toml")),
            plan_json: read(plan_dir.join("plan.json")),
            waypoints: read(plan_dir.join(format!("{MISSION}.waypoints"))),
            qgc: read(plan_dir.join(format!("{MISSION}.plan"))),
            fleet: fleet.into_bytes(),
            plan_dir,
            _silent: silent,
        }
    }

    fn of(&self, t: Target) -> &[u8] {
        match t {
            Target::Check | Target::Plan => &self.scenario,
            Target::ValidateDir | Target::Export => &self.plan_json,
            Target::ValidateWpl => &self.waypoints,
            Target::ValidateQgc => &self.qgc,
            Target::Upload => &self.fleet,
        }
    }
}

// ---------------------------------------------------------------- mutations

const NUMBERS: [&str; 22] = [
    "1e308",
    "-1e308",
    "1e309",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "0",
    "-0",
    "-0.0",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775809",
    "18446744073709551616",
    "340282366920938463463374607431768211456",
    "4294967296",
    "65536",
    "-1",
    "255",
    "256",
    "1e-320",
    "0x7f",
];

/// Replacement string contents, unquoted (a long one is made apart).
const STRINGS: [&[u8]; 12] = [
    b"",
    b"\x01\x02\x7f",
    b"\x1b[31mred\x1b[0m",
    b"tab\there",
    b"line\nbreak",
    b"nul\x00byte",
    b"\xff\xfe\xfd",
    b"caf\xc3",
    "\u{202e}bidi".as_bytes(),
    b"../../etc/passwd",
    b" ",
    b"\\u0000",
];

const BYTES: [u8; 16] = [
    b'"', b'\'', b'[', b']', b'{', b'}', b'=', b',', b':', b'\n', b'\t', 0, 0xff, 0xc3, b'#', b'\\',
];

fn pick<'a, T>(rng: &mut ChaCha8Rng, xs: &'a [T]) -> &'a T {
    &xs[rng.random_range(0..xs.len())]
}

fn long_string(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let n = *pick(rng, &[300usize, 70_000, 1_000_000]);
    vec![b'A'; n]
}

/// Byte ranges of the numbers in `text` (digits, with sign, point and exponent).
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts = text[i].is_ascii_digit()
            || (text[i] == b'-' && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        let inside_word = i > 0 && (text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_');
        if starts && !inside_word {
            let s = i;
            i += 1;
            while i < text.len()
                && (text[i].is_ascii_digit()
                    || matches!(text[i], b'.' | b'e' | b'E')
                    || (matches!(text[i], b'+' | b'-') && matches!(text[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// Byte ranges of double-quoted strings in `text`, quotes included.
fn strings(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut open = None;
    let mut i = 0;
    while i < text.len() {
        match (text[i], open) {
            (b'\\', Some(_)) => i += 1,
            (b'"', None) => open = Some(i),
            (b'"', Some(s)) => {
                out.push((s, i + 1));
                open = None;
            }
            (b'\n', Some(_)) => open = None,
            _ => {}
        }
        i += 1;
    }
    out
}

/// Byte ranges of the lines of `text`, each with its line end.
fn lines(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, b) in text.iter().enumerate() {
        if *b == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < text.len() {
        out.push((s, text.len()));
    }
    out
}

fn splice(text: &mut Vec<u8>, (s, e): (usize, usize), with: &[u8]) {
    text.splice(s..e, with.iter().copied());
}

/// One mutation of `text`, described for the failure message.
fn mutate(rng: &mut ChaCha8Rng, syntax: Syntax, text: &mut Vec<u8>) -> String {
    let n = text.len();
    let at = |rng: &mut ChaCha8Rng| rng.random_range(0..n.max(1));
    match rng.random_range(0..14u32) {
        0 if n > 0 => {
            let i = at(rng);
            let bit = rng.random_range(0..8);
            text[i] ^= 1 << bit;
            format!("flip bit {bit} of byte {i}")
        }
        1 => {
            let i = rng.random_range(0..=n);
            let b = if rng.random_bool(0.5) {
                *pick(rng, &BYTES)
            } else {
                rng.random()
            };
            text.insert(i, b);
            format!("insert byte {b:#04x} at {i}")
        }
        2 if n > 0 => {
            let i = at(rng);
            let len = rng.random_range(1..=16).min(n - i);
            text.drain(i..i + len);
            format!("delete {len} bytes at {i}")
        }
        3 => {
            let i = rng.random_range(0..=n);
            text.truncate(i);
            format!("truncate to {i} bytes")
        }
        4 | 5 => {
            let ns = numbers(text);
            if ns.is_empty() {
                return mutate(rng, syntax, text);
            }
            let span = *pick(rng, &ns);
            let with: String = if rng.random_bool(0.15) {
                format!("1{}", "0".repeat(rng.random_range(20..400)))
            } else {
                (*pick(rng, &NUMBERS)).to_owned()
            };
            let was = String::from_utf8_lossy(&text[span.0..span.1]).into_owned();
            splice(text, span, with.as_bytes());
            format!("number `{was}` at byte {} -> `{with}`", span.0)
        }
        6 => {
            let ss = strings(text);
            if ss.is_empty() {
                return mutate(rng, syntax, text);
            }
            let (s, e) = *pick(rng, &ss);
            let with = if rng.random_bool(0.2) {
                long_string(rng)
            } else {
                pick(rng, &STRINGS).to_vec()
            };
            let shown = format!("{:?}", String::from_utf8_lossy(&with[..with.len().min(24)]));
            splice(text, (s + 1, e - 1), &with);
            format!("string at byte {s} -> {shown} ({} bytes)", with.len())
        }
        7 => {
            // A value of another type in a number's place, or a string's.
            let (spans, what) = if rng.random_bool(0.5) {
                (numbers(text), "number")
            } else {
                (strings(text), "string")
            };
            if spans.is_empty() {
                return mutate(rng, syntax, text);
            }
            let span = *pick(rng, &spans);
            let with = *pick(
                rng,
                &[
                    "\"7\"", "7", "[]", "[1, 2]", "{}", "true", "\"\"", "null", "[[]]",
                ],
            );
            splice(text, span, with.as_bytes());
            format!("{what} at byte {} -> `{with}`", span.0)
        }
        8 | 9 => {
            let ls = lines(text);
            if ls.is_empty() {
                return mutate(rng, syntax, text);
            }
            let i = rng.random_range(0..ls.len());
            let (s, e) = ls[i];
            if rng.random_bool(0.5) {
                let line = text[s..e].to_vec();
                let times = *pick(rng, &[1usize, 1, 2, 50]);
                for _ in 0..times {
                    splice(text, (e, e), &line);
                }
                format!("duplicate line {} {times} time(s)", i + 1)
            } else {
                text.drain(s..e);
                format!("delete line {}", i + 1)
            }
        }
        10 => {
            let ls = lines(text);
            if ls.len() < 2 {
                return mutate(rng, syntax, text);
            }
            let a = rng.random_range(0..ls.len() - 1);
            let b = rng.random_range(a + 1..ls.len().min(a + 40));
            let block = text[ls[a].0..ls[b].1].to_vec();
            let e = ls[b].1;
            splice(text, (e, e), &block);
            format!("duplicate lines {}..={}", a + 1, b + 1)
        }
        11 if n > 0 => {
            // Non-UTF-8 or control bytes somewhere.
            let i = at(rng);
            let with = *pick(
                rng,
                &[&b"\xff"[..], b"\xc3\x28", b"\xed\xa0\x80", b"\r", b"\x00"],
            );
            splice(text, (i, i), with);
            format!("insert {with:?} at byte {i}")
        }
        _ => structured(rng, syntax, text),
    }
}

/// A mutation made on the parsed document, so that it reaches past the syntax: a key
/// dropped, an item duplicated, a value's type swapped, a number made extreme.
fn structured(rng: &mut ChaCha8Rng, syntax: Syntax, text: &mut Vec<u8>) -> String {
    let Ok(s) = std::str::from_utf8(text) else {
        return "structured: not UTF-8, left".into();
    };
    match syntax {
        Syntax::Json => {
            let Ok(mut v) = serde_json::from_str::<serde_json::Value>(s) else {
                return "structured: not JSON, left".into();
            };
            let what = json_mutate(rng, &mut v, String::new());
            *text = serde_json::to_vec_pretty(&v).unwrap();
            what
        }
        Syntax::Toml => {
            let Ok(mut v) = s.parse::<toml::Table>() else {
                return "structured: not TOML, left".into();
            };
            let what = toml_mutate(rng, &mut v);
            *text = toml::to_string(&v).unwrap_or_default().into_bytes();
            what
        }
        Syntax::Wpl => {
            // One field of one row: blank, extreme, or another row's field count.
            let mut rows: Vec<Vec<String>> = s
                .lines()
                .map(|l| l.split('\t').map(str::to_owned).collect())
                .collect();
            if rows.len() < 2 {
                return "structured: no rows, left".into();
            }
            let r = rng.random_range(1..rows.len());
            let what = if rng.random_bool(0.3) {
                let cut = rng.random_range(0..rows[r].len());
                rows[r].truncate(cut);
                format!("row {} cut to {cut} fields", r + 1)
            } else {
                let f = rng.random_range(0..rows[r].len());
                let with = (*pick(rng, &NUMBERS)).to_owned();
                rows[r][f] = with.clone();
                format!("row {} field {f} -> `{with}`", r + 1)
            };
            let mut out: String = rows
                .iter()
                .map(|r| r.join("\t"))
                .collect::<Vec<_>>()
                .join("\n");
            out.push('\n');
            *text = out.into_bytes();
            what
        }
    }
}

fn json_mutate(rng: &mut ChaCha8Rng, v: &mut serde_json::Value, at: String) -> String {
    use serde_json::Value;
    let descend = rng.random_bool(0.8);
    match v {
        Value::Object(m) if !m.is_empty() && descend => {
            let keys: Vec<String> = m.keys().cloned().collect();
            let k = pick(rng, &keys).clone();
            if rng.random_bool(0.12) {
                m.remove(&k);
                return format!("drop {at}.{k}");
            }
            json_mutate(rng, m.get_mut(&k).unwrap(), format!("{at}.{k}"))
        }
        Value::Array(a) if !a.is_empty() && descend => array_mutate(rng, a, at, json_mutate),
        _ => {
            let with = match rng.random_range(0..12) {
                0 => Value::from(f64::MAX),
                1 => Value::from(-f64::MAX),
                2 => serde_json::json!(-0.0),
                3 => Value::from(i64::MAX),
                4 => Value::from(u64::MAX),
                5 => Value::from(i64::MIN),
                6 => Value::from(0),
                7 => Value::from("x"),
                8 => Value::from(String::from_utf8_lossy(&long_string(rng)).into_owned()),
                9 => serde_json::json!([1, "a"]),
                10 => serde_json::json!({}),
                _ => Value::Null,
            };
            let shown = with.to_string();
            *v = with;
            format!("{at} -> {}", &shown[..shown.len().min(30)])
        }
    }
}

/// One mutation of a non-empty array of JSON or TOML values: an element duplicated, dropped,
/// the array emptied, or an element mutated by `inner`.
fn array_mutate<T: Clone>(
    rng: &mut ChaCha8Rng,
    a: &mut Vec<T>,
    at: String,
    inner: fn(&mut ChaCha8Rng, &mut T, String) -> String,
) -> String {
    let i = rng.random_range(0..a.len());
    match rng.random_range(0..10) {
        0 => {
            let x = a[i].clone();
            let times = *pick(rng, &[1usize, 1, 100]);
            for _ in 0..times {
                a.insert(i, x.clone());
            }
            format!("duplicate {at}[{i}] {times} time(s)")
        }
        1 => {
            a.remove(i);
            format!("drop {at}[{i}]")
        }
        2 => {
            a.clear();
            format!("empty {at}")
        }
        _ => inner(rng, &mut a[i], format!("{at}[{i}]")),
    }
}

fn toml_mutate(rng: &mut ChaCha8Rng, t: &mut toml::Table) -> String {
    fn value(rng: &mut ChaCha8Rng, v: &mut toml::Value, at: String) -> String {
        use toml::Value;
        let descend = rng.random_bool(0.8);
        match v {
            Value::Table(t) if !t.is_empty() && descend => table(rng, t, at),
            Value::Array(a) if !a.is_empty() && descend => array_mutate(rng, a, at, value),
            _ => {
                let with = match rng.random_range(0..13) {
                    0 => Value::Float(f64::MAX),
                    1 => Value::Float(-f64::MAX),
                    2 => Value::Float(f64::NAN),
                    3 => Value::Float(f64::INFINITY),
                    4 => Value::Float(-0.0),
                    5 => Value::Integer(i64::MAX),
                    6 => Value::Integer(i64::MIN),
                    7 => Value::Integer(0),
                    8 => Value::String("x".into()),
                    9 => Value::String(String::from_utf8_lossy(&long_string(rng)).into_owned()),
                    10 => Value::String("\u{1}\u{1b}[2J".into()),
                    11 => Value::Array(vec![Value::Integer(1), Value::String("a".into())]),
                    _ => Value::Boolean(true),
                };
                let shown = with.to_string();
                *v = with;
                format!("{at} -> {}", &shown[..shown.floor_char_boundary(30)])
            }
        }
    }
    fn table(rng: &mut ChaCha8Rng, t: &mut toml::Table, at: String) -> String {
        let keys: Vec<String> = t.keys().cloned().collect();
        let k = pick(rng, &keys).clone();
        if rng.random_bool(0.12) {
            t.remove(&k);
            return format!("drop {at}.{k}");
        }
        value(rng, t.get_mut(&k).unwrap(), format!("{at}.{k}"))
    }
    if t.is_empty() {
        return "structured: empty table, left".into();
    }
    table(rng, t, String::new())
}

// ---------------------------------------------------------------- running a case

/// A file tree's contents: relative path → (length, hash).
/// What a failed command changed in `work` against its snapshot `before`, if anything;
/// `rejected_kept`: a plan whose missions fail their checks, kept beside --out for a look.
fn changed(
    before: &BTreeMap<PathBuf, (u64, u64)>,
    work: &Path,
    rejected_kept: bool,
) -> Option<String> {
    let after = snapshot(work);
    let new: Vec<_> = after
        .iter()
        .filter(|(p, v)| before.get(*p) != Some(v))
        .filter(|(p, _)| !(rejected_kept && p.starts_with("out.rejected")))
        .map(|(p, _)| p.display().to_string())
        .collect();
    let gone: Vec<_> = before
        .keys()
        .filter(|p| !after.contains_key(*p))
        .map(|p| p.display().to_string())
        .collect();
    (!new.is_empty() || !gone.is_empty())
        .then(|| format!("the failure changed the directory: written {new:?}, removed {gone:?}"))
}

fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, u64)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), (0, 0));
                stack.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap_or_default();
                let mut h = DefaultHasher::new();
                bytes.hash(&mut h);
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    (bytes.len() as u64, h.finish()),
                );
            }
        }
    }
    out
}

struct Outcome {
    code: i32,
    stderr: String,
    elapsed: Duration,
}

/// Run `cmd` (stdout and stderr into files under `logs`), killing it after [`BOUND`].
fn run(mut cmd: Command, logs: &Path) -> Result<Outcome, String> {
    let out = std::fs::File::create(logs.join("stdout")).unwrap();
    let err = std::fs::File::create(logs.join("stderr")).unwrap();
    let started = Instant::now();
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .map_err(|e| format!("cannot start: {e}"))?;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > BOUND {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("still running after {BOUND:?}: killed"));
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let elapsed = started.elapsed();
    let stderr = String::from_utf8_lossy(&std::fs::read(logs.join("stderr")).unwrap()).into_owned();
    match status.code() {
        Some(code) => Ok(Outcome {
            code,
            stderr,
            elapsed,
        }),
        None => Err(format!(
            "killed by signal {:?}; stderr:\n{}",
            status.signal(),
            clip(&stderr)
        )),
    }
}

fn clip(s: &str) -> &str {
    &s[..s.floor_char_boundary(2000)]
}

/// Where a refusal says the trouble is: a line (`FILE:LINE:COL`, `line N`, serde's `line N
/// column M`) or a byte anywhere in it; else, right after the file's path, an item or key
/// path (`FILE:origin:`, `FILE: totals.makespan_h:`, `FILE: mission.items[3]:`, `FILE:
/// vehicle 2 (`, `FILE: sortie ID:`, `FILE: schema `x``), or what is not there (`FILE: no
/// ...`).
fn located(msg: &str, file: &str) -> bool {
    let digits_after = |pat: &str| {
        msg.match_indices(pat).any(|(i, _)| {
            msg[i + pat.len()..]
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
        })
    };
    if digits_after("line ") || digits_after("byte ") || msg.contains("no such line") {
        return true;
    }
    let key = |c: char| c.is_ascii_alphanumeric() || "_.[]-".contains(c);
    msg.match_indices(file).any(|(i, _)| {
        let rest = &msg[i + file.len()..];
        let Some(rest) = rest.strip_prefix(':') else {
            return false;
        };
        if rest.starts_with(|c: char| c.is_ascii_digit()) {
            return true;
        }
        let rest = rest.trim_start_matches(' ');
        if rest.starts_with("no ") || rest.starts_with("the fleet file lists no ") {
            return true;
        }
        let rest = ["vehicle ", "sortie "]
            .iter()
            .find_map(|w| rest.strip_prefix(w))
            .unwrap_or(rest);
        let end = rest.find(|c: char| !key(c)).unwrap_or(rest.len());
        end > 0
            && [":", " \"", " `", " (`"]
                .iter()
                .any(|p| rest[end..].starts_with(p))
    })
}

/// Refusals known to lack a location, with where they are being fixed; they are counted in
/// the summary, not failed, so that the suite holds the rest meanwhile.
const KNOWN: [(Target, &str, &str); 0] = [];

/// A target's line of the summary: cases, exit codes (`None`: none, killed), slowest case.
type Row = (usize, BTreeMap<Option<i32>, usize>, Duration);

struct Case {
    target: Target,
    n: usize,
}

struct Result1 {
    target: Target,
    code: Option<i32>,
    failure: Option<String>,
    /// A [`KNOWN`] refusal without a location.
    known: Option<&'static str>,
    slow: Duration,
}

fn case_rng(t: Target, n: usize) -> ChaCha8Rng {
    // Not DefaultHasher: its algorithm may change between Rust releases, and a case must
    // stay the same case.
    let seed = ((t as u64) << 32) ^ n as u64;
    ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5eed)
}

/// The mutated input of a case, and what was done to it.
fn mutated(seeds: &Seeds, c: &Case) -> (Vec<u8>, Vec<String>) {
    let mut rng = case_rng(c.target, c.n);
    let mut text = seeds.of(c.target).to_vec();
    let count = *pick(&mut rng, &[1usize, 1, 1, 2, 3]);
    let done = (0..count)
        .map(|_| mutate(&mut rng, c.target.syntax(), &mut text))
        .collect();
    (text, done)
}

fn run_case(seeds: &Seeds, root: &Path, c: &Case) -> Result1 {
    let t = c.target;
    let dir = root.join(format!("{}-{}", t.name(), c.n));
    let work = dir.join("work");
    std::fs::create_dir_all(&work).unwrap();
    let (text, done) = mutated(seeds, c);
    let file = work.join(t.file());
    std::fs::write(&file, &text).unwrap();
    // The plan the mutated file is read with, unchanged, as hard links (cheap, and any write
    // through them would show in the snapshot).
    let link = |name: &str| {
        std::fs::hard_link(seeds.plan_dir.join(name), work.join(name)).unwrap();
    };
    match t {
        Target::ValidateDir => {
            for e in std::fs::read_dir(&seeds.plan_dir).unwrap().flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.ends_with(".waypoints") {
                    link(&name);
                }
            }
        }
        Target::ValidateWpl | Target::ValidateQgc => link("plan.json"),
        _ => {}
    }
    let out = work.join("out");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sortie"));
    match t {
        Target::Check => cmd.arg("check").arg(&file),
        Target::Plan => cmd.arg("plan").arg(&file).arg("--out").arg(&out).args([
            "--quiet",
            "--time-limit",
            "0.5",
            "--headings",
            "16",
        ]),
        Target::ValidateDir => cmd.arg("validate").arg(&work),
        Target::ValidateWpl | Target::ValidateQgc => cmd.arg("validate").arg(&file),
        Target::Export => cmd.arg("export").arg(&file).arg("--out").arg(&out),
        Target::Upload => cmd
            .arg("upload")
            .arg(&seeds.plan_dir)
            .arg("--fleet")
            .arg(&file)
            .args(["--no-checks", "--heartbeat-s", "0.2", "--timeout-ms", "100"]),
    };
    let before = snapshot(&work);
    let outcome = run(cmd, &dir);
    let name = format!("{}#{}", t.name(), c.n);
    let fail = |why: String| {
        format!(
            "{name} ({}): {why}\n  rerun: SORTIE_FUZZ_CASE={name} cargo test --release --test fuzz_inputs -- --nocapture",
            done.join("; ")
        )
    };
    let mut result = Result1 {
        target: t,
        code: None,
        failure: None,
        known: None,
        slow: Duration::ZERO,
    };
    let o = match outcome {
        Ok(o) => o,
        Err(why) => {
            result.failure = Some(fail(why));
            return result;
        }
    };
    result.code = Some(o.code);
    result.slow = o.elapsed;
    let mut wrong = Vec::new();
    if !matches!(o.code, 0..=2) {
        wrong.push(format!("exit {}", o.code));
    }
    if o.stderr.contains("panicked at") {
        wrong.push("a panic".into());
    }
    if o.code != 0 {
        let error = o.stderr.find("error: ").map_or("", |i| &o.stderr[i..]);
        if error.is_empty() {
            wrong.push("no `error:` on stderr".into());
        } else if o.code == 2 {
            if !error.contains(&file.display().to_string()) {
                wrong.push("the refusal does not name the file".into());
            } else if !located(error, &file.display().to_string()) {
                match KNOWN.iter().find(|(k, m, _)| *k == t && error.contains(m)) {
                    Some((_, _, what)) => result.known = Some(what),
                    None => wrong.push("the refusal does not say where in the file".into()),
                }
            }
        }
        wrong.extend(changed(&before, &work, o.code == 1 && t == Target::Plan));
    }
    if !wrong.is_empty() {
        result.failure = Some(fail(format!(
            "{}; exit {}; stderr:\n{}",
            wrong.join(", "),
            o.code,
            clip(&o.stderr)
        )));
    } else if std::env::var_os("SORTIE_FUZZ_CASE").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

#[test]
fn no_mutated_input_hangs_panics_or_is_refused_without_a_location() {
    let started = Instant::now();
    let tmp = tempfile::tempdir().expect("tempdir");
    let only = std::env::var("SORTIE_FUZZ_CASE").ok();
    // A single case is kept for a look, so it goes where it outlives the test.
    let root = match &only {
        Some(_) => std::env::temp_dir().join("sortie-fuzz"),
        None => tmp.path().to_path_buf(),
    };
    let _ = std::fs::remove_dir_all(root.join("seed-plan"));
    std::fs::create_dir_all(&root).unwrap();
    let seeds = Seeds::make(&root);
    let plan_before = snapshot(&seeds.plan_dir);
    let scale: usize = std::env::var("SORTIE_FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut cases = Vec::new();
    for t in Target::ALL {
        for n in 0..t.cases() * scale {
            cases.push(Case { target: t, n });
        }
    }
    if let Some(want) = &only {
        cases.retain(|c| format!("{}#{}", c.target.name(), c.n) == *want);
        assert!(
            !cases.is_empty(),
            "no case {want}: TARGET#N, TARGET one of check, plan, validate-dir, validate-wpl, validate-qgc, export, upload"
        );
        let c = &cases[0];
        let _ = std::fs::remove_dir_all(root.join(format!("{}-{}", c.target.name(), c.n)));
        let (_, done) = mutated(&seeds, c);
        println!("{want}: {}", done.join("; "));
    }
    // Slow targets first, so that the two threads end together.
    cases.sort_by_key(|c| (c.target != Target::Plan, c.target != Target::Export));
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..THREADS {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(c) = cases.get(i) else { break };
                    let r = run_case(&seeds, &root, c);
                    results.lock().unwrap().push(r);
                }
            });
        }
    });
    let results = results.into_inner().unwrap();
    let mut table: BTreeMap<Target, Row> = BTreeMap::new();
    for r in &results {
        let row = table.entry(r.target).or_default();
        row.0 += 1;
        *row.1.entry(r.code).or_default() += 1;
        row.2 = row.2.max(r.slow);
    }
    println!(
        "fuzz_inputs: {} cases in {:.1} s",
        results.len(),
        started.elapsed().as_secs_f64()
    );
    println!(
        "{:<14} {:>6}  {:<40} slowest",
        "target", "cases", "exit codes"
    );
    for (t, (n, codes, slow)) in &table {
        let codes: Vec<String> = codes
            .iter()
            .map(|(c, k)| match c {
                Some(c) => format!("{c}: {k}"),
                None => format!("none: {k}"),
            })
            .collect();
        println!(
            "{:<14} {n:>6}  {:<40} {:.2} s",
            t.name(),
            codes.join(", "),
            slow.as_secs_f64()
        );
    }
    let mut known: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    for r in &results {
        if let Some(k) = r.known {
            *known.entry((r.target.name(), k)).or_default() += 1;
        }
    }
    for ((t, what), n) in &known {
        println!("known, without a location: {t}: {what}: {n} case(s)");
    }
    if let Some(want) = &only {
        let dir = root.join(want.replace('#', "-"));
        println!("case directory: {}", dir.display());
        for log in ["stdout", "stderr"] {
            println!(
                "--- {log}\n{}",
                std::fs::read_to_string(dir.join(log)).unwrap_or_default()
            );
        }
    }
    assert_eq!(
        snapshot(&seeds.plan_dir),
        plan_before,
        "upload wrote into the plan directory it was given"
    );
    let failures: Vec<&String> = results.iter().filter_map(|r| r.failure.as_ref()).collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n\n{}",
        failures.len(),
        results.len(),
        failures
            .iter()
            .take(40)
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n\n")
    );
}

// ---------------------------------------------------------------- flags

/// A command whose flag values are mutated, each run with arguments that work unmutated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum FlagCmd {
    /// `sortie plan SCENARIO --out DIR`
    Plan,
    /// `sortie export PLAN.json --out DIR`
    Export,
    /// `sortie validate MISSION.waypoints` with the airframe's figures
    Validate,
    /// `sortie validate MISSION.waypoints --scenario SCENARIO --airframe TYPE`
    ValidateScenario,
    /// `sortie upload DIR --fleet FLEET --no-checks`, toward silent ports
    Upload,
    /// `sortie fly DIR --fleet FLEET --dry-run`
    Fly,
}

/// What a flag takes, which decides its mutations and what must be refused.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// A number; `slow_above`: an in-range value above it is work (or a wait) the user asked
    /// for, not a fault, so it is not drawn (e.g. 255 headings, a 255 s heartbeat wait).
    Number { slow_above: Option<f64> },
    /// One of a few words (`--objective time`).
    Word,
    /// A path: non-UTF-8 is a valid file name here, only the empty one must be refused.
    Path,
    /// `PREFIX=VALUE`, the value a number (`--delay ID=MIN`) or an endpoint (`--vehicle ID=URL`).
    Keyed { prefix: &'static str, number: bool },
    /// A time of day or date (`--start-at`).
    Time,
}

impl FlagCmd {
    const ALL: [FlagCmd; 6] = [
        FlagCmd::Plan,
        FlagCmd::Export,
        FlagCmd::Validate,
        FlagCmd::ValidateScenario,
        FlagCmd::Upload,
        FlagCmd::Fly,
    ];

    fn name(self) -> &'static str {
        match self {
            FlagCmd::Plan => "plan",
            FlagCmd::Export => "export",
            FlagCmd::Validate => "validate",
            FlagCmd::ValidateScenario => "validate-scenario",
            FlagCmd::Upload => "upload",
            FlagCmd::Fly => "fly",
        }
    }

    fn cases(self) -> usize {
        match self {
            FlagCmd::Plan => 40,
            FlagCmd::Export => 60,
            FlagCmd::Validate => 150,
            FlagCmd::ValidateScenario => 80,
            FlagCmd::Upload => 80,
            FlagCmd::Fly => 200,
        }
    }

    /// The flags mutated, with their kind and the value the command runs with otherwise
    /// (`None`: not given unless mutated).
    fn flags(self) -> Vec<(&'static str, Kind, Option<&'static str>)> {
        let n = Kind::Number { slow_above: None };
        let headings = Kind::Number {
            slow_above: Some(48.0),
        };
        let heartbeat = Kind::Number {
            slow_above: Some(1.0),
        };
        let link = vec![
            ("--timeout-ms", n, Some("100")),
            ("--retries", n, None),
            ("--heartbeat-s", heartbeat, Some("0.2")),
            ("--window", n, None),
            ("--strategy", Kind::Word, None),
            ("--signing-key", Kind::Path, None),
            ("--home-tolerance-m", n, None),
        ];
        match self {
            FlagCmd::Plan => vec![
                ("--seed", n, None),
                ("--clusters", n, None),
                ("--objective", Kind::Word, None),
                ("--time-limit", n, Some("0.5")),
                ("--split", Kind::Word, None),
                ("--relay-delay-max", n, None),
                ("--arc-tolerance", n, None),
                ("--headings", headings, Some("16")),
                ("--climb-angle", n, None),
                ("--keep-rejected", Kind::Path, None),
            ],
            FlagCmd::Export => vec![
                ("--arc-tolerance", n, None),
                ("--headings", headings, Some("16")),
                ("--climb-angle", n, None),
            ],
            FlagCmd::Validate => vec![
                ("--speed-kmh", n, Some("300")),
                ("--endurance-h", n, Some("8")),
                ("--turn-radius-m", n, Some("50")),
                ("--max-bank-deg", n, None),
                ("--reserve", n, None),
                ("--climb-angle", n, None),
            ],
            FlagCmd::ValidateScenario => vec![
                ("--airframe", Kind::Word, Some("FY-2")),
                ("--reserve", n, None),
                ("--max-bank-deg", n, None),
                ("--climb-angle", n, None),
            ],
            FlagCmd::Upload => {
                let mut f = link;
                f.push((
                    "--vehicle",
                    Kind::Keyed {
                        prefix: "P06-FY-2-1-R1=",
                        number: false,
                    },
                    None,
                ));
                f
            }
            FlagCmd::Fly => {
                let mut f = link;
                f.extend([
                    ("--start-at", Kind::Time, None),
                    ("--time-scale", n, None),
                    ("--behind-min", n, None),
                    ("--silent-s", n, None),
                    ("--log-dir", Kind::Path, None),
                    (
                        "--delay",
                        Kind::Keyed {
                            prefix: "P01-FY-1-1-S1=",
                            number: true,
                        },
                        None,
                    ),
                ]);
                f
            }
        }
    }
}

/// Number-like values: out of range, not finite, enormous, negative, empty, not numbers.
const FLAG_NUMBERS: [&str; 36] = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "infinity",
    "1e308",
    "-1e308",
    "1e309",
    "-1",
    "-0",
    "0",
    "-0.0",
    "1e-320",
    "0.5",
    "7",
    "255",
    "256",
    "65536",
    "4294967296",
    "9223372036854775808",
    "18446744073709551616",
    "340282366920938463463374607431768211456",
    "0x10",
    "1_000",
    "1,5",
    " 7",
    "7 ",
    "",
    "  ",
    "\u{663}",
    "\u{ff11}",
    "1e",
    "-",
    "--",
    "true",
];

/// Values no numeric flag takes: whatever its range, these are not a number in it.
fn never_a_number(v: &[u8]) -> bool {
    let Ok(s) = std::str::from_utf8(v) else {
        return true;
    };
    let t = s.trim();
    t.is_empty()
        || t.parse::<f64>().is_ok_and(|x| !x.is_finite())
        || ["1e308", "-1e308", "-1"].contains(&t)
}

const FLAG_WORDS: [&str; 8] = ["time", "linkage", "spec", "FY-2", "FY-9", "", "TIME", "S-1"];
const FLAG_TIMES: [&str; 14] = [
    "now",
    "now+60",
    "now+1e308",
    "now+nan",
    "now+-5",
    "now+",
    "25:61",
    "12:00:60",
    "12:00",
    "2026-13-01T00:00Z",
    "9999-12-31T23:59Z",
    "0000-01-01T00:00Z",
    "2026-01-01T00:00+99:00",
    "",
];
const NOT_UTF8: [&[u8]; 4] = [b"\xff", b"7\xff", b"\xc3\x28", b"\xed\xa0\x80"];

/// One mutated value for a flag of `kind`, as bytes (it may not be UTF-8).
fn flag_value(rng: &mut ChaCha8Rng, kind: Kind, work: &Path) -> Vec<u8> {
    let number = |rng: &mut ChaCha8Rng| -> Vec<u8> {
        match rng.random_range(0..10u32) {
            0 => pick(rng, &NOT_UTF8).to_vec(),
            1 => format!("1{}", "0".repeat(rng.random_range(20..400))).into_bytes(),
            2 => format!(
                "{}",
                rng.random::<f64>() * 10f64.powi(rng.random_range(-3..12))
            )
            .into_bytes(),
            3 => format!("-{}", rng.random_range(1..100_000u32)).into_bytes(),
            _ => pick(rng, &FLAG_NUMBERS).as_bytes().to_vec(),
        }
    };
    match kind {
        Kind::Number { .. } => number(rng),
        Kind::Word => match rng.random_range(0..4u32) {
            0 => pick(rng, &NOT_UTF8).to_vec(),
            1 => number(rng),
            _ => pick(rng, &FLAG_WORDS).as_bytes().to_vec(),
        },
        Kind::Path => {
            let mut p = work.as_os_str().as_encoded_bytes().to_vec();
            match rng.random_range(0..6u32) {
                0 => Vec::new(),
                1 => {
                    p.extend(b"/\xff\xfe");
                    p
                }
                2 => {
                    p.extend(b"/nowhere/at/all");
                    p
                }
                3 => p,
                4 => b"/proc/nope".to_vec(),
                _ => {
                    p.extend(b"/key with spaces \x1b[31m");
                    p
                }
            }
        }
        Kind::Keyed { prefix, number: n } => {
            let value = if n {
                number(rng)
            } else {
                match rng.random_range(0..4u32) {
                    0 => b"udpout:127.0.0.1:99999".to_vec(),
                    1 => b"tcp:127.0.0.1:1".to_vec(),
                    2 => pick(rng, &NOT_UTF8).to_vec(),
                    _ => number(rng),
                }
            };
            match rng.random_range(0..5u32) {
                0 => value,
                1 => [b"NOBODY=".as_slice(), &value].concat(),
                _ => [prefix.as_bytes(), &value].concat(),
            }
        }
        Kind::Time => match rng.random_range(0..4u32) {
            0 => pick(rng, &NOT_UTF8).to_vec(),
            1 => number(rng),
            _ => pick(rng, &FLAG_TIMES).as_bytes().to_vec(),
        },
    }
}

/// Whether `value` is an in-range number above a flag's `slow_above` (see [`Kind::Number`]).
fn slow(kind: Kind, value: &[u8]) -> bool {
    let Kind::Number {
        slow_above: Some(above),
    } = kind
    else {
        return false;
    };
    std::str::from_utf8(value)
        .ok()
        .and_then(|s| s.trim().parse::<f64>().ok())
        .is_some_and(|x| x.is_finite() && x > above && x <= 3600.0)
}

struct FlagCase {
    cmd: FlagCmd,
    n: usize,
}

/// The flag a case mutates, its kind, the value, and whether it is given as `--flag=VALUE`.
fn flag_mutation(c: &FlagCase, work: &Path) -> (&'static str, Kind, Vec<u8>, bool) {
    let seed = (0xf1a9u64 << 40) ^ ((c.cmd as u64) << 32) ^ c.n as u64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let flags = c.cmd.flags();
    let (flag, kind, _) = *pick(&mut rng, &flags);
    let value = loop {
        let v = flag_value(&mut rng, kind, work);
        if !slow(kind, &v) {
            break v;
        }
    };
    (flag, kind, value, rng.random_bool(0.5))
}

fn shown(v: &[u8]) -> String {
    format!("{:?}", String::from_utf8_lossy(&v[..v.len().min(40)]))
}

fn run_flag_case(seeds: &Seeds, root: &Path, c: &FlagCase) -> Result1 {
    use std::ffi::OsString;
    let dir = root.join(format!("flag-{}-{}", c.cmd.name(), c.n));
    let work = dir.join("work");
    std::fs::create_dir_all(&work).unwrap();
    let (flag, kind, value, joined) = flag_mutation(c, &work);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = repo.join("missions/paper.toml");
    let out = work.join("out");
    let link = |name: &str| {
        std::fs::hard_link(seeds.plan_dir.join(name), work.join(name)).unwrap();
        work.join(name)
    };
    let mut args: Vec<OsString> = vec![c.cmd.name().split('-').next().unwrap().into()];
    match c.cmd {
        FlagCmd::Plan => {
            args.extend([scenario.clone().into(), "--out".into(), out.clone().into()]);
            args.push("--quiet".into());
        }
        FlagCmd::Export => {
            args.extend([link("plan.json").into(), "--out".into(), out.clone().into()]);
        }
        FlagCmd::Validate => args.push(link(&format!("{MISSION}.waypoints")).into()),
        FlagCmd::ValidateScenario => {
            args.push(link(&format!("{MISSION}.waypoints")).into());
            args.extend(["--scenario".into(), scenario.clone().into()]);
        }
        FlagCmd::Upload | FlagCmd::Fly => {
            let fleet = work.join("fleet.toml");
            std::fs::write(&fleet, &seeds.fleet).unwrap();
            args.extend([
                seeds.plan_dir.clone().into(),
                "--fleet".into(),
                fleet.into(),
            ]);
            args.push(
                if c.cmd == FlagCmd::Upload {
                    "--no-checks"
                } else {
                    "--dry-run"
                }
                .into(),
            );
        }
    }
    for (f, _, default) in c.cmd.flags() {
        if let (Some(v), true) = (default, f != flag) {
            args.extend([f.into(), v.into()]);
        }
    }
    let value_os = os_bytes(&value);
    if joined {
        let mut a = OsString::from(format!("{flag}="));
        a.push(&value_os);
        args.push(a);
    } else {
        args.extend([OsString::from(flag), value_os]);
    }
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sortie"));
    cmd.args(&args);
    let before = snapshot(&work);
    let outcome = run(cmd, &dir);
    let name = format!("{}#{}", c.cmd.name(), c.n);
    let form = if joined {
        format!("{flag}={}", shown(&value))
    } else {
        format!("{flag} {}", shown(&value))
    };
    let fail = |why: String| {
        format!(
            "{name} ({form}): {why}\n  rerun: SORTIE_FUZZ_FLAG_CASE={name} cargo test --release --test fuzz_inputs -- --nocapture"
        )
    };
    let mut result = Result1 {
        target: Target::Check,
        code: None,
        failure: None,
        known: None,
        slow: Duration::ZERO,
    };
    let o = match outcome {
        Ok(o) => o,
        Err(why) => {
            result.failure = Some(fail(why));
            return result;
        }
    };
    result.code = Some(o.code);
    result.slow = o.elapsed;
    let mut wrong = Vec::new();
    if !matches!(o.code, 0..=2) {
        wrong.push(format!("exit {}", o.code));
    }
    if o.stderr.contains("panicked at") {
        wrong.push("a panic".into());
    }
    let must_refuse = match kind {
        Kind::Number { .. } => never_a_number(&value),
        Kind::Path => value.is_empty(),
        Kind::Word | Kind::Time => std::str::from_utf8(&value).is_err() || value.is_empty(),
        Kind::Keyed { .. } => false,
    };
    if must_refuse && o.code != 2 {
        wrong.push("a value no such flag takes was not refused (exit 2)".into());
    }
    if o.code == 2 {
        let error = o.stderr.find("error: ").map_or("", |i| &o.stderr[i..]);
        let path = String::from_utf8_lossy(&value).into_owned();
        let named = error.contains(flag) || (kind == Kind::Path && error.contains(&path));
        if error.is_empty() {
            wrong.push("no `error:` on stderr".into());
        } else if !named {
            wrong.push(format!("the refusal does not name {flag}"));
        }
    }
    if o.code != 0 {
        wrong.extend(changed(
            &before,
            &work,
            o.code == 1 && c.cmd == FlagCmd::Plan,
        ));
    }
    if !wrong.is_empty() {
        result.failure = Some(fail(format!(
            "{}; exit {}; stderr:\n{}",
            wrong.join(", "),
            o.code,
            clip(&o.stderr)
        )));
    } else if std::env::var_os("SORTIE_FUZZ_FLAG_CASE").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

/// `OsString` from bytes that may not be UTF-8: on Unix any bytes are one.
fn os_bytes(b: &[u8]) -> std::ffi::OsString {
    use std::os::unix::ffi::OsStrExt;
    std::ffi::OsStr::from_bytes(b).to_owned()
}

#[test]
fn no_mutated_flag_hangs_panics_or_is_refused_without_naming_it() {
    let started = Instant::now();
    let tmp = tempfile::tempdir().expect("tempdir");
    let only = std::env::var("SORTIE_FUZZ_FLAG_CASE").ok();
    let root = match &only {
        Some(_) => std::env::temp_dir().join("sortie-fuzz-flags"),
        None => tmp.path().to_path_buf(),
    };
    let _ = std::fs::remove_dir_all(root.join("seed-plan"));
    std::fs::create_dir_all(&root).unwrap();
    let seeds = Seeds::make(&root);
    let plan_before = snapshot(&seeds.plan_dir);
    let scale: usize = std::env::var("SORTIE_FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut cases = Vec::new();
    for cmd in FlagCmd::ALL {
        for n in 0..cmd.cases() * scale {
            cases.push(FlagCase { cmd, n });
        }
    }
    if let Some(want) = &only {
        cases.retain(|c| format!("{}#{}", c.cmd.name(), c.n) == *want);
        assert!(
            !cases.is_empty(),
            "no case {want}: COMMAND#N, COMMAND one of plan, export, validate, validate-scenario, upload, fly"
        );
        let c = &cases[0];
        let _ = std::fs::remove_dir_all(root.join(format!("flag-{}-{}", c.cmd.name(), c.n)));
    }
    cases.sort_by_key(|c| (c.cmd != FlagCmd::Plan, c.cmd != FlagCmd::Upload));
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..THREADS {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(c) = cases.get(i) else { break };
                    let r = run_flag_case(&seeds, &root, c);
                    results.lock().unwrap().push((c.cmd, r));
                }
            });
        }
    });
    let results = results.into_inner().unwrap();
    let mut table: BTreeMap<FlagCmd, Row> = BTreeMap::new();
    for (cmd, r) in &results {
        let row = table.entry(*cmd).or_default();
        row.0 += 1;
        *row.1.entry(r.code).or_default() += 1;
        row.2 = row.2.max(r.slow);
    }
    println!(
        "fuzz_inputs (flags): {} cases in {:.1} s",
        results.len(),
        started.elapsed().as_secs_f64()
    );
    for (cmd, (n, codes, slow)) in &table {
        let codes: Vec<String> = codes
            .iter()
            .map(|(c, k)| match c {
                Some(c) => format!("{c}: {k}"),
                None => format!("none: {k}"),
            })
            .collect();
        println!(
            "{:<18} {n:>6}  {:<40} {:.2} s",
            cmd.name(),
            codes.join(", "),
            slow.as_secs_f64()
        );
    }
    if let Some(want) = &only {
        let dir = root.join(format!("flag-{}", want.replace('#', "-")));
        println!("case directory: {}", dir.display());
        for log in ["stdout", "stderr"] {
            println!(
                "--- {log}\n{}",
                std::fs::read_to_string(dir.join(log)).unwrap_or_default()
            );
        }
    }
    assert_eq!(
        snapshot(&seeds.plan_dir),
        plan_before,
        "a command wrote into the plan directory it was given"
    );
    let failures: Vec<&String> = results
        .iter()
        .filter_map(|(_, r)| r.failure.as_ref())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n\n{}",
        failures.len(),
        results.len(),
        failures
            .iter()
            .take(40)
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n\n")
    );
}
