//! A raw capture from a recording (issue 27): `tier2 decode` on an MCAP file is refused with
//! the commands that read it (it used to print 185,809 CRC errors for `suit.mcap`), and `tier2
//! export raw` writes the recording's bridge bytes (`/raw`) as the capture `decode` reads —
//! every packet the recording decoded, and no error.

mod common;
use common::{s, tier2};

#[test]
fn decode_refuses_a_recording_and_reads_its_exported_capture() {
    let dir = common::scratch_dir("capture");
    let rec = dir.join("still.mcap");
    let o = tier2(&[
        "simulate",
        "--motion",
        "still",
        "--duration",
        "3",
        "--out",
        s(&rec),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let o = tier2(&["decode", s(&rec)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "decode took a recording");
    assert_ne!(o.status.code(), Some(101), "{err}");
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(
        err.contains("is an MCAP recording, not a raw capture"),
        "{err}"
    );
    assert!(
        err.contains(&format!("`tier2 replay {}`", s(&rec))),
        "{err}"
    );
    assert!(err.contains("`tier2 export raw"), "{err}");

    let capture = dir.join("still.bin");
    let o = tier2(&["export", "raw", s(&rec), "--out", s(&capture)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let size = std::fs::metadata(&capture).unwrap().len();
    assert!(
        err.contains(&format!("exported {size} bytes of bridge 0")),
        "{err}"
    );

    // The packets the recording holds, decoded from the capture with nothing rejected.
    let bytes = std::fs::read(&rec).unwrap();
    let packets = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic.ends_with("/packet"))
        .count();
    assert!(packets > 1000, "{packets} packets in 3 s of nine boards");
    let o = tier2(&["decode", s(&capture)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let summary = text.lines().find(|l| l.contains(" accepted, ")).unwrap();
    assert!(
        summary.starts_with(&format!(
            "{size} bytes, {packets} frames: {packets} accepted, 0 rejected (0 CRC,"
        )),
        "{summary}"
    );
    // And `export raw` leaves alone what has no bridge bytes to give.
    let o = tier2(&["export", "raw", s(&rec), "--out", s(&capture), "--truth"]);
    assert!(!o.status.success());
}
