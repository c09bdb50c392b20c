use super::*;
use crate::clock::utc_string;
use crate::free_space::FLOOR_BYTES;
use crate::messages::Time;
use crate::schemas;
use crate::topics;

#[test]
fn rotation_continues_after_the_highest_number_not_in_a_gap() {
    let dir = std::env::temp_dir().join(format!("tier2-rotation-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // suit-0001 and suit-0002 were deleted; suit-0003 is the newest recording left.
    std::fs::write(dir.join("suit-0003.mcap"), b"old").unwrap();
    std::fs::write(dir.join("suit-notes.mcap"), b"not numbered").unwrap();
    let rotation = Rotation {
        max_bytes: Some(1 << 20),
        max_duration_ns: None,
    };
    let r = Recorder::with_rotation(&dir.join("suit.mcap"), rotation).unwrap();
    assert_eq!(r.path(), dir.join("suit-0004.mcap"));
    r.finish().unwrap();
    assert_eq!(std::fs::read(dir.join("suit-0003.mcap")).unwrap(), b"old");
}

#[test]
fn a_huge_number_beside_the_series_neither_wraps_it_nor_truncates_its_files() {
    let dir = std::env::temp_dir().join(format!("tier2-wrap-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Issue 31: this made the next number wrap to 0, and every restart truncated suit-0000.
    std::fs::write(dir.join("suit-18446744073709551615.mcap"), b"planted").unwrap();
    std::fs::write(dir.join("suit-0000.mcap"), b"old").unwrap();
    std::fs::write(dir.join("suit-0007.mcap"), b"old").unwrap();
    let rotation = Rotation {
        max_bytes: Some(1 << 20),
        max_duration_ns: None,
    };
    for expected in ["suit-0008.mcap", "suit-0009.mcap"] {
        let r = Recorder::with_rotation(&dir.join("suit.mcap"), rotation).unwrap();
        assert_eq!(r.path(), dir.join(expected));
        r.finish().unwrap();
    }
    assert_eq!(std::fs::read(dir.join("suit-0000.mcap")).unwrap(), b"old");
    // The last number allowed taken: the series is full, said so, nothing overwritten.
    let last = format!("suit-{MAX_SERIES_NUMBER}.mcap");
    std::fs::write(dir.join(&last), b"last").unwrap();
    let err = Recorder::with_rotation(&dir.join("suit.mcap"), rotation)
        .err()
        .expect("a full series is refused");
    assert!(err.to_string().contains("used up"), "{err}");
    assert_eq!(std::fs::read(dir.join(&last)).unwrap(), b"last");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn times_are_unix_times_and_log_times_never_step_back() {
    let dir = std::env::temp_dir().join(format!("tier2-clock-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("clock.mcap");
    let zero = 1_800_000_000_000_000_000;
    let mut r = Recorder::with_clock_zero(&path, Rotation::default(), zero).unwrap();
    let c = r
        .channel(topics::DIAGNOSTICS, schemas::DIAGNOSTICS)
        .unwrap();
    // An estimate stamped before the packet that produced it was written.
    r.write_to(c, 50, &serde_json::json!({})).unwrap();
    r.write_to(c, 10, &serde_json::json!({})).unwrap();
    assert_eq!(r.time(10), Time::from_ns(zero + 10));
    r.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let times: Vec<(u64, u64)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .map(|m| (m.log_time, m.publish_time))
        .collect();
    assert_eq!(times, [(zero + 50, zero + 50), (zero + 50, zero + 10)]);
    assert!(utc_string(zero).starts_with("2027-01-15T08:00:00"));
}

/// The disk the recorder sees in `a_nearly_full_disk_ends_the_recording_with_a_finished_file`.
static FREE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(u64::MAX);

fn filling_disk(_: &Path) -> std::io::Result<u64> {
    Ok(FREE.load(std::sync::atomic::Ordering::Relaxed))
}

#[test]
fn a_nearly_full_disk_ends_the_recording_with_a_finished_file() {
    use std::sync::atomic::Ordering::Relaxed;
    let dir = crate::free_space::tests_dir("reserve");
    let path = dir.join("full.mcap");
    FREE.store(u64::MAX, Relaxed);
    let mut r = Recorder::with_free_space(&path, Rotation::default(), 0, filling_disk).unwrap();
    let c = r
        .channel(topics::DIAGNOSTICS, schemas::DIAGNOSTICS)
        .unwrap();
    let mut written = 0;
    let mut stopped = None;
    for i in 0..20_000u64 {
        // 100 ms of recorded time per message: a chunk closes every 10 messages.
        let t = i * 100_000_000;
        if i == 300 {
            // Less than the reserve: its floor plus this file's summary.
            FREE.store(FLOOR_BYTES + 1000, Relaxed);
        }
        match r.write_to(c, t, &serde_json::json!({ "i": i, "pad": "x".repeat(200) })) {
            Ok(()) => written += 1,
            Err(e) => {
                stopped = Some(e);
                break;
            }
        }
    }
    let e = stopped.expect("the recorder never stopped on a nearly full disk");
    assert!(matches!(e, RecordError::DiskNearlyFull { .. }), "{e}");
    assert!(e.to_string().contains("disk nearly full"), "{e}");
    // Stopped at the first chunk close after the disk filled, and refuses more, politely.
    assert!((300..=310).contains(&written), "{written}");
    let again = r.write_to(c, 1 << 40, &serde_json::json!({}));
    assert!(matches!(again, Err(RecordError::DiskNearlyFull { .. })));
    let summary = r.finish().unwrap();
    // Every message is in a finished file, the one whose chunk close met the full disk
    // last: summary and footer, so an indexed reader (the mcap crate's, which needs the
    // summary) reads it.
    let bytes = std::fs::read(&path).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().expect("no summary");
    let stats = s.stats.expect("no statistics");
    let kept = written as u64 + 1;
    assert_eq!(stats.message_count, kept);
    assert_eq!(summary.messages[topics::DIAGNOSTICS], kept);
    assert_eq!(
        mcap::MessageStream::new(&bytes).unwrap().count() as u64,
        kept
    );

    // A restart on that disk refuses at once and leaves no file.
    FREE.store(1000, Relaxed);
    let again = dir.join("again.mcap");
    let e = Recorder::with_free_space(&again, Rotation::default(), 0, filling_disk)
        .err()
        .expect("started on a full disk");
    assert!(matches!(e, RecordError::NoRoom { free: 1000, .. }), "{e}");
    assert!(!again.exists());
    FREE.store(u64::MAX, Relaxed);
}
