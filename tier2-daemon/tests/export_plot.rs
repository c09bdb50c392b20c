//! The export and plot tools (issue 7): `tier2 export bvh` round-trips through a BVH parser
//! and its forward kinematics reproduce the CSV's joints, `tier2 plot` writes valid SVG
//! figures, and bad recordings give errors that name the problem (never a panic).

use std::collections::BTreeMap;
use std::path::Path;

use fusion::body::BodyDimensions;

mod common;
use common::{fails_with, natural_recording, ok, s, tier2, tools_dir as dir};

/// A parsed joint: name, parent, offset, channel count, end site offset.
type BvhJoint = (String, Option<usize>, [f64; 3], usize, Option<[f64; 3]>);

/// A small BVH parser: joints, frames.
#[derive(Debug)]
struct Bvh {
    joints: Vec<BvhJoint>,
    frame_time: f64,
    frames: Vec<Vec<f64>>,
}

fn parse_bvh(text: &str) -> Bvh {
    let mut tokens = text.split_whitespace().peekable();
    assert_eq!(tokens.next(), Some("HIERARCHY"));
    let mut joints: Vec<BvhJoint> = Vec::new();
    let mut stack: Vec<Option<usize>> = Vec::new(); // joint index per open brace (None: end site)
    let num = |t: Option<&str>| -> f64 { t.unwrap().parse().unwrap() };
    loop {
        let t = tokens.next().expect("unexpected end of HIERARCHY");
        match t {
            "ROOT" | "JOINT" => {
                let name = tokens.next().unwrap().to_string();
                let parent = stack.iter().rev().find_map(|s| *s);
                assert_eq!(
                    t == "ROOT",
                    parent.is_none(),
                    "{name}: ROOT must be outermost"
                );
                joints.push((name, parent, [0.0; 3], 0, None));
                assert_eq!(tokens.next(), Some("{"));
                stack.push(Some(joints.len() - 1));
            }
            "End" => {
                assert_eq!(tokens.next(), Some("Site"));
                assert_eq!(tokens.next(), Some("{"));
                stack.push(None);
            }
            "OFFSET" => {
                let v = [num(tokens.next()), num(tokens.next()), num(tokens.next())];
                match stack.last().unwrap() {
                    Some(j) => joints[*j].2 = v,
                    None => {
                        let owner = stack.iter().rev().find_map(|s| *s).unwrap();
                        joints[owner].4 = Some(v);
                    }
                }
            }
            "CHANNELS" => {
                let n = num(tokens.next()) as usize;
                let names: Vec<&str> = (0..n).map(|_| tokens.next().unwrap()).collect();
                let rot = &names[n - 3..];
                assert_eq!(rot, ["Zrotation", "Xrotation", "Yrotation"]);
                let j = stack.last().unwrap().unwrap();
                joints[j].3 = n;
            }
            "}" => {
                stack.pop().unwrap();
                if stack.is_empty() {
                    break;
                }
            }
            other => panic!("unexpected token {other:?} in HIERARCHY"),
        }
    }
    assert_eq!(tokens.next(), Some("MOTION"));
    assert_eq!(tokens.next(), Some("Frames:"));
    let n = num(tokens.next()) as usize;
    assert_eq!(tokens.next(), Some("Frame"));
    assert_eq!(tokens.next(), Some("Time:"));
    let frame_time = num(tokens.next());
    let per_frame: usize = joints.iter().map(|j| j.3).sum();
    let values: Vec<f64> = tokens.map(|t| t.parse().unwrap()).collect();
    assert_eq!(
        values.len(),
        n * per_frame,
        "MOTION holds {n} frames of {per_frame} values"
    );
    Bvh {
        joints,
        frame_time,
        frames: values.chunks(per_frame).map(|c| c.to_vec()).collect(),
    }
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn apply(a: &M3, v: [f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn rot(axis: usize, deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// World positions of every joint and end site (by joint name; end sites as `NAME/end`).
fn forward_kinematics(bvh: &Bvh, frame: &[f64]) -> BTreeMap<String, [f64; 3]> {
    let mut world: Vec<(M3, [f64; 3])> = Vec::new();
    let mut out = BTreeMap::new();
    let mut i = 0;
    for (name, parent, offset, channels, end) in &bvh.joints {
        let (pos, zxy) = if *channels == 6 {
            let p = [frame[i], frame[i + 1], frame[i + 2]];
            (p, &frame[i + 3..i + 6])
        } else {
            let (r, p) = &world[parent.unwrap()];
            let o = apply(r, *offset);
            ([p[0] + o[0], p[1] + o[1], p[2] + o[2]], &frame[i..i + 3])
        };
        i += channels;
        let local = mul(&mul(&rot(2, zxy[0]), &rot(0, zxy[1])), &rot(1, zxy[2]));
        let r = match parent {
            Some(p) => mul(&world[*p].0, &local),
            None => local,
        };
        if let Some(e) = end {
            let o = apply(&r, *e);
            out.insert(
                format!("{name}/end"),
                [pos[0] + o[0], pos[1] + o[1], pos[2] + o[2]],
            );
        }
        out.insert(name.clone(), pos);
        world.push((r, pos));
    }
    out
}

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
    assert_eq!(header[..4], ["t_s", "segment", "sensor", "qw"]);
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
