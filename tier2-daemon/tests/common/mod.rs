//! What the command-line tests share: running the built `tier2`, and a scratch directory per
//! test binary. Each test file uses part of it.
#![allow(dead_code)]

pub mod bvh;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;

/// A directory of this test process' own under the system's temporary directory.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tier2-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The `tier2` under test: this build's, or `TIER2_BIN` (e.g. an older release, to show a
/// test failing on it).
pub fn tier2_bin() -> PathBuf {
    std::env::var_os("TIER2_BIN").map_or_else(|| env!("CARGO_BIN_EXE_tier2").into(), PathBuf::from)
}

/// `tier2 ARGS` with no stdin, its output collected.
pub fn tier2(args: &[&str]) -> Output {
    Command::new(tier2_bin())
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// `tier2 ARGS`, which must succeed; its stdout.
pub fn ok(args: &[&str]) -> String {
    let out = tier2(args);
    assert!(
        out.status.success(),
        "tier2 {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Progress bars are hidden when stderr is not a terminal.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains('\u{1b}'),
        "escape codes on a non-terminal stderr: {err:?}"
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A path as the command-line argument it is (the tests' paths are UTF-8).
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A loopback TCP port nothing listens on right now (the OS picks it; it is free again when
/// this returns, so a test binds it soon after).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Whether python3 can import the real peer `module` (PyPI package `package`). Without it the
/// test says why and passes as skipped, unless `REQUIRE_PEERS=1` (as `.ci/run` sets it), when a
/// missing peer is a failure.
pub fn python_peer(module: &str, package: &str) -> bool {
    let why = match Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
    {
        Ok(o) if o.status.success() => return true,
        Ok(_) => format!("{package} is not installed (pip install {package})"),
        Err(e) => format!("python3 cannot run: {e}"),
    };
    if std::env::var("REQUIRE_PEERS").as_deref() == Ok("1") {
        panic!("REQUIRE_PEERS=1 but {why}");
    }
    eprintln!("skipped: {why}");
    false
}

/// The address a daemon started with `--live 127.0.0.1:0` logs that it bound (the system's
/// choice of port), read from its stderr; the lines after it stay in `stderr`.
pub fn logged_live_address(stderr: &mut std::io::BufReader<std::process::ChildStderr>) -> String {
    use std::io::BufRead;
    let mut line = String::new();
    while stderr.read_line(&mut line).unwrap() > 0 {
        if let Some(i) = line.find("127.0.0.1:") {
            let rest = &line[i..];
            let end = rest.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == ':'));
            return rest[..end.unwrap_or(rest.len())].to_string();
        }
        line.clear();
    }
    panic!("the daemon exited without logging its listening address");
}

/// The scratch directory of the tool tests.
pub fn tools_dir() -> PathBuf {
    scratch_dir("tools")
}

/// Seed of the calibration-poses recording.
pub const CAL_SEED: u64 = 11;
/// Seed of the natural-motion recording.
pub const NATURAL_SEED: u64 = 4;

/// Fails without a panic (exit code 101 is Rust's panic), with `needle` in the message.
pub fn fails_with(args: &[&str], needle: &str) {
    let out = tier2(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "tier2 {args:?} succeeded");
    assert_ne!(
        out.status.code(),
        Some(101),
        "tier2 {args:?} panicked: {err}"
    );
    assert!(
        err.contains(needle),
        "tier2 {args:?}: {err:?} lacks {needle:?}"
    );
}

/// 72 s of the calibration poses (all nine boards), simulated once.
pub fn calibration_recording() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let p = tools_dir().join("poses.mcap");
        let seed = CAL_SEED.to_string();
        ok(&[
            "simulate",
            "--motion",
            "calibration-poses",
            "--duration",
            "72",
            "--seed",
            &seed,
            "--out",
            s(&p),
            "--json",
        ]);
        p
    })
}

/// 5 s of natural motion, simulated once. The boards square (the garment still calibrated on
/// its wearer): `export --truth` takes the truth's boards as the configuration sews them.
pub fn natural_recording() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let p = tools_dir().join("natural.mcap");
        let seed = NATURAL_SEED.to_string();
        ok(&[
            "simulate",
            "--mounting",
            "nominal",
            "--duration",
            "5",
            "--seed",
            &seed,
            "--out",
            s(&p),
            "--json",
        ]);
        p
    })
}

/// 10 s of walking (seed 3), simulated once per test binary.
pub fn walk_recording() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let p = tools_dir().join("walk.mcap");
        ok(&[
            "simulate",
            "--motion",
            "walk",
            "--duration",
            "10",
            "--seed",
            "3",
            "--out",
            s(&p),
        ]);
        p
    })
}
