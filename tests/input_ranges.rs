//! Numbers a vehicle command is given that no flight or link has: refused as bad input
//! (exit 2) with the range named, before any socket opens or process starts.

use std::net::UdpSocket;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

struct Run {
    code: Option<i32>,
    stderr: String,
}

fn sortie(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .output()
        .expect("runs");
    Run {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A socket standing for a vehicle that listens: whatever sortie sends it, it has.
fn vehicle() -> (UdpSocket, String) {
    let sock = UdpSocket::bind("127.0.0.1:0").expect("binds");
    sock.set_read_timeout(Some(Duration::from_millis(300)))
        .expect("timeout");
    let url = format!("udpout:{}", sock.local_addr().expect("addr"));
    (sock, url)
}

fn heard(sock: &UdpSocket) -> bool {
    let mut buf = [0u8; 512];
    sock.recv(&mut buf).is_ok()
}

/// `sortie upload FILE --vehicle A=URL --no-checks` with `extra`.
fn upload(file: &str, url: &str, extra: &[&str]) -> Run {
    let target = format!("A={url}");
    let mut args = vec!["upload", file, "--vehicle", &target, "--no-checks"];
    args.extend_from_slice(extra);
    sortie(&args)
}

/// Refused as bad input, saying `words`.
fn refused(run: &Run, words: &str) {
    assert_eq!(run.code, Some(2), "{}", run.stderr);
    assert!(run.stderr.contains(words), "`{words}` in {}", run.stderr);
}

fn waypoints(dir: &Path, items: usize) -> String {
    let mut text = String::from(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.3632620\t149.1652370\t584\t1\n\
         1\t0\t3\t22\t15\t0\t0\t0\t-35.3632620\t149.1652370\t300\t1\n",
    );
    for seq in 2..items {
        text.push_str(&format!(
            "{seq}\t0\t3\t16\t0\t0\t0\t0\t-35.36\t149.16\t300\t1\n"
        ));
    }
    let file = dir.join(format!("m{items}.waypoints"));
    std::fs::write(&file, text).expect("write");
    file.to_string_lossy().into_owned()
}

/// 65 536 items cannot be counted by MISSION_COUNT: the file is refused when read, so no
/// vehicle is ever reached (it once failed only after the connection, exit 1).
#[test]
fn upload_refuses_65536_items_before_any_socket_opens() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = waypoints(dir.path(), 65_536);
    let (sock, url) = vehicle();
    let r = upload(&file, &url, &["--heartbeat-s", "1"]);
    refused(&r, "m65536.waypoints: line 65537: 65536 items or more");
    assert!(r.stderr.contains("at most 65535 items"), "{}", r.stderr);
    assert!(!r.stderr.contains("waiting for heartbeat"), "{}", r.stderr);
    assert!(!heard(&sock), "sortie sent the vehicle something");
}

/// Link flags out of range: refused before the vehicle is reached. A heartbeat wait of 1e300 s
/// once panicked in `Duration::from_secs_f64` (exit 101).
#[test]
fn link_flags_out_of_range_are_refused_before_any_socket_opens() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = waypoints(dir.path(), 5);
    let out = dir.path().join("back.waypoints");
    for (flag, value, words) in [
        (
            "--heartbeat-s",
            "1e300",
            "--heartbeat-s 1e300 s; it must be finite and above 0 and at most 3600 s",
        ),
        (
            "--heartbeat-s",
            "inf",
            "--heartbeat-s inf s; it must be finite",
        ),
        (
            "--timeout-ms",
            "999999999",
            "--timeout-ms 999999999: it must be within 1..=60000 ms",
        ),
        (
            "--retries",
            "4000000000",
            "--retries 4000000000: it must be within 0..=100",
        ),
    ] {
        let (sock, url) = vehicle();
        refused(&upload(&file, &url, &[flag, value]), words);
        let down = sortie(&[
            "download",
            "--connect",
            &url,
            "--out",
            out.to_str().unwrap(),
            flag,
            value,
        ]);
        assert_eq!(
            down.code,
            Some(2),
            "download {flag} {value}: {}",
            down.stderr
        );
        assert!(down.stderr.contains(words), "`{words}` in {}", down.stderr);
        assert!(
            !heard(&sock),
            "{flag} {value}: sortie sent the vehicle something"
        );
        assert!(!out.exists());
    }
    let (sock, url) = vehicle();
    let down = sortie(&[
        "download",
        "--connect",
        &url,
        "--out",
        out.to_str().unwrap(),
        "--sysid",
        "0",
        "--heartbeat-s",
        "1",
    ]);
    assert_eq!(down.code, Some(2), "{}", down.stderr);
    assert!(
        down.stderr
            .contains("--sysid 0: a vehicle's system id is within 1..=254"),
        "{}",
        down.stderr
    );
    assert!(!heard(&sock));
    refused(
        &upload(&file, &url, &["--home-tolerance-m", "1e30"]),
        "--home-tolerance-m 1e30 m; it must be finite and above 0 and at most 20000000 m",
    );
    assert!(!heard(&sock));
}

/// A fleet file's `home` (the simulated vehicle's start) is a position on the Earth.
#[test]
fn a_fleet_files_home_out_of_range_is_refused_naming_the_vehicle() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = waypoints(dir.path(), 5);
    let (sock, url) = vehicle();
    let fleet = dir.path().join("fleet.toml");
    std::fs::write(
        &fleet,
        format!("[[vehicle]]\nid = \"A\"\nconnect = \"{url}\"\nsysid = 3\nhome = [-35.36, 149.16, -1e39]\n"),
    )
    .expect("write");
    let r = sortie(&[
        "upload",
        &file,
        "--fleet",
        fleet.to_str().unwrap(),
        "--no-checks",
    ]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("fleet.toml:5: vehicle 1 (`A`): home altitude (AMSL): -1e39 m; it must be finite and within -500..=39000 m"),
        "{}",
        r.stderr
    );
    assert!(!heard(&sock));
}

#[test]
fn plan_flags_out_of_range_are_refused_before_planning() {
    // A time limit or a relay delay the clock cannot add panicked in Duration (exit 101).
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let scenario = format!("{}/missions/paper.toml", env!("CARGO_MANIFEST_DIR"));
    for (flag, value, range) in [
        ("--time-limit", "1e308", "within 0..=604800 s"),
        ("--time-limit", "-1", "within 0..=604800 s"),
        ("--time-limit", "nan", "within 0..=604800 s"),
        ("--relay-delay-max", "1e308", "within 0..=1000 h"),
        ("--relay-delay-max", "inf", "within 0..=1000 h"),
    ] {
        let arg = format!("{flag}={value}");
        let run = sortie(&[
            "plan",
            &scenario,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            &arg,
        ]);
        refused(&run, range);
        assert!(run.stderr.contains(flag), "{}", run.stderr);
        assert!(!out.exists(), "{flag} {value}: wrote {}", out.display());
    }
}

#[test]
fn sitl_up_places_bad_utf8_in_the_fleet_file_at_its_byte_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = dir.path().join("fleet.toml");
    std::fs::write(
        &fleet,
        b"[[vehicle]]\nid = \"P01-FY-1-1-S1\"\nconnect = \"udp:127.0.0.1:14550\"\nsysid = 1\nname = \"\xff\"\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["sitl", "up", "--fleet"])
        .arg(&fleet)
        .arg("--plan")
        .arg(dir.path())
        .arg("--sitl-dir")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("sitl"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    // The 0xff is byte 83, on line 5.
    assert!(
        err.contains("fleet.toml: byte 83: invalid UTF-8 (line 5)"),
        "{err}"
    );
}

/// What the flag fuzz (tests/fuzz_inputs.rs) found, one case each: a value clap alone would
/// reject without the flag's name (a negative number taken for a flag, bytes that are not
/// UTF-8), or a flag no one checked.
#[test]
fn a_flag_value_that_is_negative_not_utf8_or_not_finite_is_refused_naming_the_flag() {
    use std::os::unix::ffi::OsStrExt;
    let repo = env!("CARGO_MANIFEST_DIR");
    let scenario = format!("{repo}/missions/paper.toml");
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let run = |args: &[&std::ffi::OsStr]| {
        let o = Command::new(env!("CARGO_BIN_EXE_sortie"))
            .args(args)
            .output()
            .expect("runs");
        Run {
            code: o.status.code(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        }
    };
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    let plan = |flag: &'static str, value: &std::ffi::OsStr| {
        run(&[
            os("plan"),
            std::ffi::OsStr::new(&scenario),
            os("--out"),
            out.as_os_str(),
            os("--quiet"),
            os(flag),
            value,
        ])
    };
    // A negative number or -inf after a flag is the flag's value, refused by its range.
    refused(
        &plan("--time-limit", os("-1")),
        "--time-limit -1: a time limit must be within 0..=604800 s",
    );
    refused(
        &plan("--climb-angle", os("-inf")),
        "--climb-angle -inf°: it must lie strictly between 0 and 90",
    );
    refused(
        &plan("--objective", os("--quiet")),
        "invalid value '--quiet' for '--objective <OBJECTIVE>'",
    );
    // Not UTF-8: which flag, which byte.
    refused(
        &plan("--seed", std::ffi::OsStr::from_bytes(b"7\xff")),
        "--seed: `7\u{fffd}` is not UTF-8 (byte 1 of the value is 0xff)",
    );
    let joined = run(&[
        os("validate"),
        os("x.waypoints"),
        std::ffi::OsStr::from_bytes(b"--reserve=0.\xc3\x28"),
    ]);
    refused(
        &joined,
        "--reserve: `0.\u{fffd}(` is not UTF-8 (byte 2 of the value is 0xc3)",
    );
    // A flag checked where it enters, before planning: the climb angle used to be refused
    // only once the routes were planned (and by export as plan.json's "option climb angle").
    refused(
        &plan("--climb-angle", os("1e308")),
        "--climb-angle 1e308°: it must lie strictly between 0 and 90",
    );
    assert!(!out.exists(), "a refused plan wrote {}", out.display());
    // fly's alert thresholds: NaN and negative were taken (and no alert ever fired).
    let fleet = dir.path().join("fleet.toml");
    std::fs::write(
        &fleet,
        "[[vehicle]]\nid = \"P01-FY-1-1-S1\"\nconnect = \"udpout:127.0.0.1:9\"\nsysid = 11\n",
    )
    .expect("write");
    for (flag, value, says) in [
        (
            "--behind-min",
            "nan",
            "--behind-min NaN min; it must be finite and within 0..=10080 min",
        ),
        (
            "--behind-min",
            "-1",
            "--behind-min -1 min; it must be finite and within 0..=10080 min",
        ),
        (
            "--silent-s",
            "inf",
            "--silent-s inf s; it must be finite and above 0 and at most 3600 s",
        ),
    ] {
        let r = sortie(&[
            "fly",
            dir.path().to_str().expect("utf-8"),
            "--fleet",
            fleet.to_str().expect("utf-8"),
            "--dry-run",
            flag,
            value,
        ]);
        refused(&r, says);
    }
}
