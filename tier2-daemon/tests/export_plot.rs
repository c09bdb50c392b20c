//! The export and plot tools (issue 7): `tier2 export bvh` round-trips through a BVH parser
//! and its forward kinematics reproduce the CSV's joints, `tier2 plot` writes valid SVG
//! figures, and bad recordings give errors that name the problem (never a panic).

use std::path::Path;

use fusion::body::BodyDimensions;

mod common;
use common::bvh::{forward_kinematics, parse_bvh};
use common::{fails_with, natural_recording, ok, s, tier2, tools_dir as dir};

#[test]
fn bvh_round_trip_matches_the_configured_body_and_the_csv() {
    let rec = natural_recording();
    let d = BodyDimensions {
        torso_length: 0.52,
        torso_depth: 0.22,
        shoulder_width: 0.38,
        hip_width: 0.2,
        upper_arm: 0.31,
        forearm: 0.27,
        thigh: 0.45,
        shin: 0.41,
    };
    let suit = dir().join("body.toml");
    std::fs::write(
        &suit,
        format!(
            "[body]\ntorso_length = {}\ntorso_depth = {}\nshoulder_width = {}\nhip_width = {}\n\
             upper_arm = {}\nforearm = {}\nthigh = {}\nshin = {}\n",
            d.torso_length,
            d.torso_depth,
            d.shoulder_width,
            d.hip_width,
            d.upper_arm,
            d.forearm,
            d.thigh,
            d.shin
        ),
    )
    .unwrap();
    let bvh_path = dir().join("natural.bvh");
    let csv_path = dir().join("natural.csv");
    for (fmt, p) in [("bvh", &bvh_path), ("csv", &csv_path)] {
        ok(&["export", fmt, s(rec), "--out", s(p), "--config", s(&suit)]);
    }
    let bvh = parse_bvh(&std::fs::read_to_string(&bvh_path).unwrap());

    // Joints: the root, the neck and two per limb chain; nine carry a segment's rotation.
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "Pelvis",
            "Neck",
            "LeftShoulder",
            "LeftElbow",
            "RightShoulder",
            "RightElbow",
            "LeftHip",
            "LeftKnee",
            "RightHip",
            "RightKnee"
        ]
    );
    let by = |n: &str| bvh.joints.iter().find(|j| j.0 == n).unwrap();
    let len = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let close = |a: f64, b: f32| (a - f64::from(b)).abs() < 1e-5;
    assert!(close(len(by("Neck").2), d.torso_length));
    for side in ["Left", "Right"] {
        let sh = by(&format!("{side}Shoulder")).2;
        assert!(close(sh[0].abs(), d.shoulder_width / 2.0) && close(sh[1], d.torso_length));
        let hip = by(&format!("{side}Hip")).2;
        assert!(close(hip[0].abs(), d.hip_width / 2.0) && close(len([hip[1], hip[2], 0.0]), 0.0));
        assert!(close(len(by(&format!("{side}Elbow")).2), d.upper_arm));
        assert!(close(
            len(by(&format!("{side}Elbow")).4.unwrap()),
            d.forearm
        ));
        assert!(close(len(by(&format!("{side}Knee")).2), d.thigh));
        assert!(close(len(by(&format!("{side}Knee")).4.unwrap()), d.shin));
    }
    assert!(
        by("LeftShoulder").2[0] < 0.0,
        "the wearer's left is −X (west)"
    );

    // Frames: the garment's 60 Hz body frames, one CSV row per frame and segment.
    assert!(
        (1.0 / bvh.frame_time - 60.0).abs() < 1e-6,
        "{} fps",
        1.0 / bvh.frame_time
    );
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..6],
        ["t_s", "segment", "sensor", "acquired_s", "held", "qw"]
    );
    assert!(header.iter().filter(|h| h.ends_with("_m")).count() == 6);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), bvh.frames.len() * 9);
    assert!(bvh.frames.len() > 250, "{} frames in 5 s", bvh.frames.len());

    // Forward kinematics of the BVH reproduce the CSV's joints: BVH (X, Y, Z) = (east, up,
    // −north), relative to the pelvis.
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (sj, sx, ej, ex) = (
        col("start_joint"),
        col("start_x_m"),
        col("end_joint"),
        col("end_x_m"),
    );
    let bvh_name = |csv: &str| -> &str {
        match csv {
            "neck" => "Neck",
            "left_shoulder" => "LeftShoulder",
            "left_elbow" => "LeftElbow",
            "left_wrist" => "LeftElbow/end",
            "right_shoulder" => "RightShoulder",
            "right_elbow" => "RightElbow",
            "right_wrist" => "RightElbow/end",
            "left_hip" => "LeftHip",
            "left_knee" => "LeftKnee",
            "left_ankle" => "LeftKnee/end",
            "right_hip" => "RightHip",
            "right_knee" => "RightKnee",
            "right_ankle" => "RightKnee/end",
            _ => "Pelvis",
        }
    };
    let mut worst = 0.0f64;
    for k in [0usize, bvh.frames.len() / 2, bvh.frames.len() - 1] {
        let fk = forward_kinematics(&bvh, &bvh.frames[k]);
        let frame_rows = &rows[k * 9..k * 9 + 9];
        let pelvis: Vec<f64> = frame_rows[0][sx..sx + 3]
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(frame_rows[0][sj], "pelvis");
        let root = fk["Pelvis"];
        for row in frame_rows {
            for (jcol, xcol) in [(sj, sx), (ej, ex)] {
                let p: Vec<f64> = row[xcol..xcol + 3]
                    .iter()
                    .map(|v| v.parse().unwrap())
                    .collect();
                let rel = [p[0] - pelvis[0], p[1] - pelvis[1], p[2] - pelvis[2]];
                let want = [rel[0], rel[2], -rel[1]];
                let got = fk[bvh_name(row[jcol])];
                let e = len([
                    got[0] - root[0] - want[0],
                    got[1] - root[1] - want[1],
                    got[2] - root[2] - want[2],
                ]);
                worst = worst.max(e);
            }
        }
    }
    println!("BVH forward kinematics vs CSV joints: worst {worst:.2e} m");
    assert!(worst < 2e-3, "BVH joints {worst} m from the CSV's");

    // The truth exports the same way, frame for frame.
    let truth_path = dir().join("natural_truth.bvh");
    ok(&[
        "export",
        "bvh",
        s(rec),
        "--out",
        s(&truth_path),
        "--config",
        s(&suit),
        "--truth",
    ]);
    let truth = parse_bvh(&std::fs::read_to_string(&truth_path).unwrap());
    assert_eq!(truth.joints.len(), bvh.joints.len());
    assert_eq!(truth.frames.len(), bvh.frames.len());
    // Standing still for the first seconds: estimate and truth agree on where the wrists are.
    let (a, b) = (
        forward_kinematics(&bvh, &bvh.frames[60]),
        forward_kinematics(&truth, &truth.frames[60]),
    );
    for j in ["LeftElbow/end", "RightElbow/end"] {
        let e = len([a[j][0] - b[j][0], a[j][1] - b[j][1], a[j][2] - b[j][2]]);
        assert!(e < 0.1, "{j}: estimate {e} m from truth");
    }
}

fn svg_size(path: &Path) -> (u32, u32) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.trim_end().ends_with("</svg>"),
        "{} is cut short",
        path.display()
    );
    let start = text.find("<svg").expect("no <svg> root");
    let tag = &text[start..start + text[start..].find('>').unwrap()];
    let attr = |name: &str| -> u32 {
        let k = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        tag[k..k + tag[k..].find('"').unwrap()].parse().unwrap()
    };
    assert!(tag.contains("xmlns=\"http://www.w3.org/2000/svg\""));
    (attr("width"), attr("height"))
}

#[test]
fn plots_are_svg_figures_of_the_expected_size() {
    use tier2_tools::plot::{LIMB_FIGURE_SIZE, STICK_FIGURE_SIZE};
    let out = dir().join("figs");
    let listed = ok(&[
        "plot",
        s(natural_recording()),
        "--out",
        s(&out),
        "--at",
        "1.5,4",
    ]);
    let files: Vec<&str> = listed.lines().collect();
    assert_eq!(files.len(), 9 + 2, "{listed}");
    for f in &files {
        let p = Path::new(f);
        let size = svg_size(p);
        let text = std::fs::read_to_string(p).unwrap();
        if f.contains("limb_") {
            assert_eq!(size, LIMB_FIGURE_SIZE);
            // Estimate, truth and the error panel.
            assert!(text.contains("estimated") && text.contains("true"));
            assert!(text.contains("error angle"));
        } else {
            assert!(f.contains("stick_"));
            assert_eq!(size, STICK_FIGURE_SIZE);
            assert!(text.contains("truth") && text.contains("estimate"));
        }
        assert!(text.matches("<polyline").count() > 5, "{f} has no lines");
    }
    assert!(out.join("limb_left_forearm.svg").exists());
    assert!(out.join("stick_1.50s.svg").exists());

    // A recording without truth (a replay) plots the estimate only.
    let replayed = dir().join("replayed.mcap");
    ok(&["replay", s(natural_recording()), "--out", s(&replayed)]);
    let out2 = dir().join("figs_real");
    ok(&["plot", s(&replayed), "--out", s(&out2)]);
    let text = std::fs::read_to_string(out2.join("limb_torso.svg")).unwrap();
    assert!(text.contains("no truth recorded") && !text.contains("error angle"));
    assert_eq!(svg_size(&out2.join("limb_torso.svg")), LIMB_FIGURE_SIZE);
}

#[test]
fn export_and_plot_refuse_bad_recordings_without_panicking() {
    let junk = dir().join("junk.mcap");
    std::fs::write(&junk, b"garbage").unwrap();
    let out = dir().join("x.bvh");
    fails_with(
        &["export", "bvh", s(&junk), "--out", s(&out)],
        "not an MCAP recording",
    );
    fails_with(
        &["plot", s(&junk), "--out", s(&dir().join("f"))],
        "junk.mcap",
    );
    // A recording cut in half: what precedes the damage is used, or a clear error.
    let bytes = std::fs::read(natural_recording()).unwrap();
    let cut = dir().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let r = tier2(&["export", "csv", s(&cut), "--out", s(&dir().join("cut.csv"))]);
    assert_ne!(
        r.status.code(),
        Some(101),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    // The magic alone: no orientation channels.
    let empty = dir().join("empty.mcap");
    std::fs::write(&empty, &bytes[..8]).unwrap();
    fails_with(
        &["export", "bvh", s(&empty), "--out", s(&out)],
        "orientation",
    );
    // Truth only in simulations.
    let replayed = dir().join("replayed_for_truth.mcap");
    ok(&["replay", s(natural_recording()), "--out", s(&replayed)]);
    fails_with(
        &[
            "export",
            "csv",
            s(&replayed),
            "--out",
            s(&dir().join("t.csv")),
            "--truth",
        ],
        "only simulations record truth",
    );
}

/// A copy of `rec` as a studio records it: every topic under `/<suit>/`, once per suit.
fn as_studio(rec: &Path, suits: &[&str], out: &Path) {
    let bytes = std::fs::read(rec).unwrap();
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(out).unwrap())).unwrap();
    let mut channels = std::collections::HashMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        for suit in suits {
            let topic = format!("/{suit}{}", m.channel.topic);
            let id = *channels.entry(topic.clone()).or_insert_with(|| {
                let schema = m.channel.schema.as_ref().map_or(0, |sc| {
                    w.add_schema(&sc.name, &sc.encoding, &sc.data).unwrap()
                });
                w.add_channel(
                    schema,
                    &topic,
                    &m.channel.message_encoding,
                    &Default::default(),
                )
                .unwrap()
            });
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: m.sequence,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                },
                &m.data,
            )
            .unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn a_studio_recording_is_read_one_suit_at_a_time() {
    let studio = dir().join("studio.mcap");
    as_studio(natural_recording(), &["alice", "bob"], &studio);
    // Without --suit: the suits are named, nothing is written.
    let csv = dir().join("studio.csv");
    for args in [
        vec!["export", "csv", s(&studio), "--out", s(&csv)],
        vec!["plot", s(&studio), "--out", s(&dir().join("studio-figs"))],
        vec![
            "replay",
            s(&studio),
            "--out",
            s(&dir().join("studio-replay.mcap")),
        ],
    ] {
        fails_with(
            &args,
            "studio recording of 2 suit(s): alice, bob; name one with --suit",
        );
    }
    assert!(!csv.exists());
    fails_with(
        &[
            "export",
            "csv",
            s(&studio),
            "--out",
            s(&csv),
            "--suit",
            "carol",
        ],
        "holds no suit \"carol\": its suits are alice, bob",
    );
    fails_with(
        &[
            "export",
            "csv",
            s(natural_recording()),
            "--out",
            s(&csv),
            "--suit",
            "alice",
        ],
        "it is not a studio recording",
    );
    // With it: the suit's export is the recording's own.
    let own = dir().join("own.csv");
    ok(&["export", "csv", s(natural_recording()), "--out", s(&own)]);
    ok(&[
        "export",
        "csv",
        s(&studio),
        "--out",
        s(&csv),
        "--suit",
        "bob",
    ]);
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap(),
        std::fs::read_to_string(&own).unwrap()
    );
    let figs = dir().join("studio-figs");
    let listed = ok(&["plot", s(&studio), "--out", s(&figs), "--suit", "alice"]);
    assert_eq!(listed.lines().count(), 9 + 3, "{listed}");
    let replayed = dir().join("studio-replay.mcap");
    ok(&[
        "replay",
        s(&studio),
        "--out",
        s(&replayed),
        "--suit",
        "alice",
    ]);
    ok(&[
        "export",
        "csv",
        s(&replayed),
        "--out",
        s(&dir().join("r.csv")),
    ]);
    assert!(
        std::fs::read_to_string(dir().join("r.csv"))
            .unwrap()
            .lines()
            .count()
            > 9 * 100
    );
}
