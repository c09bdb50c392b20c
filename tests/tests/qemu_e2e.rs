//! The Tier-1 firmware end to end: build the `qemu-an386` board (nine nodes on the simulated
//! garment, bridge output on UART0), run it in `qemu-system-arm -machine mps2-an386` for a fixed
//! number of ticks, and decode the captured UART0 bytes with `protocol::Decoder`.
//!
//! Without qemu-system-arm or the thumbv7em-none-eabihf target the test says why and passes as
//! skipped — unless `REQUIRE_QEMU=1` (as `.ci/run` sets it), when that is a failure.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use firmware_tier1::NodeConfig;
use protocol::{Decoder, Packet, PacketKind, SensorId, MAX_SENSORS};

/// Ticks per node: 10 s of the garment at 60 Hz, 100 compass cycles, and one periodic
/// announce per node (every 600 packets, at a phase set by the sensor id).
const TICKS: u32 = 600;
/// Sensors on the garment (thesis sec. 3.3).
const NODES: usize = 9;
/// A full packet every 6th data packet at 60 Hz: the 10 Hz compass.
const COMPASS_EVERY: u32 = 6;
/// QEMU gets this long before the test gives up on it.
const QEMU_TIMEOUT: Duration = Duration::from_secs(240);

fn board_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("firmware-tier1")
        .join("boards")
        .join("qemu-an386")
}

/// Why the test cannot run here, if it cannot.
fn missing_prerequisite() -> Option<String> {
    let qemu = Command::new("qemu-system-arm")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    if !matches!(qemu, Ok(s) if s.success()) {
        return Some(
            "qemu-system-arm is not installed (Debian: apt-get install qemu-system-arm)".into(),
        );
    }
    let sysroot = Command::new("rustc")
        .args(["--print", "sysroot"])
        .output()
        .ok()?;
    let sysroot = String::from_utf8_lossy(&sysroot.stdout).trim().to_string();
    let target = Path::new(&sysroot).join("lib/rustlib/thumbv7em-none-eabihf");
    if !target.exists() {
        return Some("the thumbv7em-none-eabihf target is not installed (rustup target add thumbv7em-none-eabihf)".into());
    }
    None
}

fn build_firmware() -> PathBuf {
    let dir = board_dir();
    let target_dir = dir.join("target");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // A clean environment for the cross build: host-only flags of the outer `cargo test` must
    // not reach the Cortex-M4F build, and the board has its own target dir.
    let status = Command::new(cargo)
        .args(["build", "--release", "--quiet"])
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", &target_dir)
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_TARGET")
        .status()
        .expect("run cargo build for the qemu-an386 board");
    assert!(
        status.success(),
        "building {} failed: {status}",
        dir.display()
    );
    target_dir.join("thumbv7em-none-eabihf/release/tier1-qemu-an386")
}

struct Run {
    uart: Vec<u8>,
    stdout: String,
}

fn run_qemu(elf: &Path, ticks: u32) -> Run {
    let out_dir = std::env::temp_dir().join(format!("tier1-qemu-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).unwrap();
    let uart_file = out_dir.join("uart0.bin");
    let _ = std::fs::remove_file(&uart_file);
    // UART0 goes to a file: on stdio QEMU's -nographic monitor would take 0x01 bytes of the
    // binary stream as its escape key. Semihosting gives the firmware its arguments and its exit.
    let mut child = Command::new("qemu-system-arm")
        .args([
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-nographic",
            "-monitor",
            "none",
        ])
        .arg("-serial")
        .arg(format!("file:{}", uart_file.display()))
        .arg("-semihosting-config")
        .arg(format!(
            "enable=on,target=native,arg=tier1,arg=ticks={ticks}"
        ))
        .arg("-kernel")
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start qemu-system-arm");
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > QEMU_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("qemu did not exit within {QEMU_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let output = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        status.success(),
        "firmware exited with {status}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let uart = std::fs::read(&uart_file).expect("UART0 capture");
    let _ = std::fs::remove_dir_all(&out_dir);
    eprintln!(
        "qemu ran {ticks} ticks in {:.1} s; firmware said:\n{stdout}",
        started.elapsed().as_secs_f64()
    );
    Run { uart, stdout }
}

#[test]
fn nine_nodes_in_qemu_reach_the_decoder_intact() {
    if let Some(why) = missing_prerequisite() {
        if std::env::var("REQUIRE_QEMU").as_deref() == Ok("1") {
            panic!("REQUIRE_QEMU=1 but {why}");
        }
        eprintln!("skipped: {why}");
        return;
    }
    let elf = build_firmware();
    let run = run_qemu(&elf, TICKS);
    assert!(
        run.stdout.contains(&format!("ticks={TICKS}")),
        "firmware summary missing:\n{}",
        run.stdout
    );

    let mut decoder = Decoder::new();
    let mut data: Vec<Vec<Packet>> = vec![Vec::new(); MAX_SENSORS];
    let mut announces = [0u32; MAX_SENSORS];
    let mut errors = Vec::new();
    for item in decoder.feed(&run.uart) {
        match item {
            Ok(p @ Packet::Announce(_)) => announces[p.header().sensor.index()] += 1,
            Ok(p) => data[p.header().sensor.index()].push(p),
            Err(e) => errors.push(e),
        }
    }
    if let Some(e) = decoder.finish() {
        errors.push(e);
    }
    let stats = *decoder.stats();
    assert!(errors.is_empty(), "decode errors: {errors:?}");
    assert_eq!(stats.crc_errors, 0);
    assert_eq!(stats.frames_rejected(), 0);
    assert_eq!(
        stats.lost_packets(),
        0,
        "sequence gaps: {:?}",
        stats.sensors
    );

    let present: Vec<usize> = (0..MAX_SENSORS).filter(|&i| !data[i].is_empty()).collect();
    assert_eq!(
        present,
        (0..NODES).collect::<Vec<_>>(),
        "sensor ids on the wire"
    );
    for (id, packets) in data.iter().enumerate().take(NODES) {
        assert_eq!(packets.len() as u32, TICKS, "sensor {id}: data packets");
        let config = NodeConfig::garment(SensorId::new(id as u8).unwrap());
        let every = u32::from(config.announce_every);
        let periodic = (1..TICKS)
            .filter(|n| n % every == config.announce_phase())
            .count() as u32;
        assert_eq!(
            announces[id],
            1 + periodic,
            "sensor {id}: boot and periodic announces"
        );
        for (i, p) in packets.iter().enumerate() {
            assert_eq!(
                p.header().seq,
                i as u8,
                "sensor {id}: packet {i} sequence number"
            );
            let want = if i as u32 % COMPASS_EVERY == 0 {
                PacketKind::Full
            } else {
                PacketKind::Half
            };
            assert_eq!(p.kind(), want, "sensor {id}: packet {i} kind");
            assert!(
                p.header().faults.none(),
                "sensor {id}: packet {i} faults {:?}",
                p.header().faults
            );
        }
    }
}
