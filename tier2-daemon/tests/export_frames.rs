//! `tier2 export` carries what was recorded (issue 27): every orientation message of a
//! walking recording, read here with the `mcap` crate rather than tier2's reader, is one CSV
//! row and one BVH frame, in order, at its acquisition time. Before, frames were timed by the
//! messages' log times, and a third of the rows repeated an estimate while others were never
//! shown.

use std::collections::BTreeMap;

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion};

mod common;
use common::bvh::{parse_bvh, world_rotations};
use common::{ok, s, scratch_dir, walk_recording};

/// One recorded estimate: acquisition time (Unix ns, the message's own `timestamp`) and the
/// board's orientation.
#[derive(Debug, Clone, Copy)]
struct Recorded {
    t_ns: u64,
    board: UnitQuaternion<f64>,
}

fn quat(v: &serde_json::Value) -> UnitQuaternion<f64> {
    let c = |k: &str| v[k].as_f64().unwrap();
    UnitQuaternion::from_quaternion(Quaternion::new(c("w"), c("x"), c("y"), c("z")))
}

/// Each sensor's orientation messages (segment name, estimates in file order).
fn recorded(path: &std::path::Path) -> BTreeMap<u8, (String, Vec<Recorded>)> {
    let bytes = std::fs::read(path).unwrap();
    let mut out: BTreeMap<u8, (String, Vec<Recorded>)> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let Some(id) = m
            .channel
            .topic
            .strip_prefix("/sensor/")
            .and_then(|t| t.strip_suffix("/orientation"))
        else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let ts = &v["timestamp"];
        let t_ns = ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap();
        let e = out
            .entry(id.parse().unwrap())
            .or_insert_with(|| (v["segment"].as_str().unwrap().to_string(), Vec::new()));
        e.1.push(Recorded {
            t_ns,
            board: quat(&v["orientation"]),
        });
    }
    out
}

/// One CSV row's time, sensor, acquisition time and segment orientation.
struct Row {
    t_s: f64,
    sensor: u8,
    acquired_s: f64,
    held: bool,
    q: UnitQuaternion<f64>,
}

fn csv_rows(text: &str) -> BTreeMap<String, Vec<Row>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let find = |n: &str| header.iter().position(|h| *h == n);
    let col = |n: &str| find(n).unwrap();
    let (t, seg, sensor) = (col("t_s"), col("segment"), col("sensor"));
    // Older exports lack the two (and fail below on what they carry).
    let (acq, held) = (find("acquired_s"), find("held"));
    let qc = [col("qw"), col("qx"), col("qy"), col("qz")];
    let mut out: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    for line in lines {
        let c: Vec<&str> = line.split(',').collect();
        let f = |i: usize| c[i].parse::<f64>().unwrap();
        out.entry(c[seg].to_string()).or_default().push(Row {
            t_s: f(t),
            sensor: c[sensor].parse().unwrap(),
            acquired_s: acq.map_or(f64::NAN, f),
            held: held.is_some_and(|h| c[h] == "1"),
            q: UnitQuaternion::from_quaternion(Quaternion::new(
                f(qc[0]),
                f(qc[1]),
                f(qc[2]),
                f(qc[3]),
            )),
        });
    }
    out
}

/// The rotation `shown` differs from `board` by: the board's alignment to its segment, the
/// same for every estimate while the alignment holds.
fn offset(board: &UnitQuaternion<f64>, shown: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    board.inverse() * shown
}

#[test]
fn every_recorded_estimate_is_one_csv_row_and_one_bvh_frame_in_order() {
    let dir = scratch_dir("export-frames");
    let rec = walk_recording();
    let (csv, bvh) = (dir.join("walk.csv"), dir.join("walk.bvh"));
    ok(&["export", "csv", s(rec), "--out", s(&csv)]);
    ok(&["export", "bvh", s(rec), "--out", s(&bvh)]);
    let recorded = recorded(rec);
    assert_eq!(recorded.len(), 9, "nine boards recorded");
    let rows = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    let t0 = recorded.values().map(|r| r.1[0].t_ns).min().unwrap();
    let frames = rows.values().next().unwrap().len();
    let frame_s = rows.values().next().unwrap()[1].t_s;

    for (id, (segment, estimates)) in &recorded {
        let rows = &rows[segment];
        assert_eq!(rows.len(), frames, "{segment}: a row in every frame");
        assert!(rows.iter().all(|r| r.sensor == *id));
        // Without the CSV's own bookkeeping: the rows, with consecutive repeats of one
        // quaternion collapsed, are the recorded estimates in order, one each. The estimates
        // that share an acquisition time with the next (the first packets of a session arrive
        // together) are one instant: the later stands for it.
        let distinct: Vec<&Recorded> = estimates
            .iter()
            .enumerate()
            .filter(|(i, e)| estimates.get(i + 1).is_none_or(|n| n.t_ns != e.t_ns))
            .map(|(_, e)| e)
            .collect();
        let mut shown: Vec<&Row> = vec![&rows[0]];
        for r in &rows[1..] {
            if r.q.angle_to(&shown[shown.len() - 1].q) > 1e-9 {
                shown.push(r);
            }
        }
        let repeats = rows.len() - shown.len();
        assert!(
            shown.len() + 1 >= distinct.len() && shown.len() <= distinct.len(),
            "{segment}: {} estimates at distinct times, {} distinct rows ({repeats} of {} rows \
             repeat the row before)",
            distinct.len(),
            shown.len(),
            rows.len()
        );
        assert!(
            repeats * 100 <= rows.len(),
            "{segment}: {repeats} of {} rows repeat the one before",
            rows.len()
        );
        // Each shown row is its estimate: the same acquisition time (µs, the CSV's precision)
        // and the board's orientation with one constant alignment removed, in order.
        let by_time: BTreeMap<u64, &Recorded> = distinct
            .iter()
            .map(|e| ((e.t_ns - t0) / 1000, *e))
            .collect();
        let mut last_t = None;
        let mut alignment = None;
        for r in rows.iter().filter(|r| !r.held) {
            let key = (r.acquired_s * 1e6).round() as u64;
            let e = by_time
                .range(key.saturating_sub(1)..=key + 1)
                .next()
                .map(|(_, e)| *e)
                .unwrap_or_else(|| panic!("{segment}: no estimate acquired at {} s", r.acquired_s));
            assert!(last_t < Some(e.t_ns), "{segment}: estimates out of order");
            last_t = Some(e.t_ns);
            let a = offset(&e.board, &r.q);
            let a0 = *alignment.get_or_insert(a);
            assert!(
                a.angle_to(&a0).to_degrees() < 0.05,
                "{segment} at {} s: the row is not its estimate ({:.3}° off)",
                r.t_s,
                a.angle_to(&a0).to_degrees()
            );
            // Its frame is the one nearest its acquisition, or at most ¾ of a frame later.
            let late = (r.t_s - r.acquired_s) / frame_s;
            assert!(
                (-0.5 - 1e-3..=0.75 + 1e-3).contains(&late),
                "{segment}: shown {late:.2} frames after it was acquired"
            );
        }
        // A held row repeats the row before it, and says so.
        for w in rows.windows(2) {
            if w[1].held {
                assert_eq!(w[1].acquired_s, w[0].acquired_s, "{segment}");
            }
        }
    }

    // The BVH has the same frames: each segment's world rotation is its CSV row's, in BVH
    // axes (X east, Y up, Z south) and relative to the rest pose: one constant rotation per
    // segment between the two, over every frame.
    let bvh = parse_bvh(&std::fs::read_to_string(&bvh).unwrap());
    assert_eq!(bvh.frames.len(), frames, "one BVH frame per CSV frame");
    assert!((bvh.frame_time - frame_s).abs() < 1e-6, "frame time");
    let enu_to_bvh = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
    let segment_of_joint = [
        ("Pelvis", "torso"),
        ("LeftShoulder", "left_upper_arm"),
        ("LeftElbow", "left_forearm"),
        ("RightShoulder", "right_upper_arm"),
        ("RightElbow", "right_forearm"),
        ("LeftHip", "left_thigh"),
        ("LeftKnee", "left_shin"),
        ("RightHip", "right_thigh"),
        ("RightKnee", "right_shin"),
    ];
    let mut rest: BTreeMap<&str, UnitQuaternion<f64>> = BTreeMap::new();
    for (k, frame) in bvh.frames.iter().enumerate() {
        let world = world_rotations(&bvh, frame);
        for (joint, segment) in segment_of_joint {
            let j = bvh.joints.iter().position(|j| j.0 == joint).unwrap();
            let m = Matrix3::from_fn(|r, c| world[j][r][c]);
            let enu = enu_to_bvh.transpose() * m * enu_to_bvh;
            let g = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(enu));
            let d = rows[segment][k].q.inverse() * g;
            let d0 = *rest.entry(segment).or_insert(d);
            assert!(
                d.angle_to(&d0).to_degrees() < 0.05,
                "BVH frame {k}, {joint}: not the CSV's {segment} ({:.3}°)",
                d.angle_to(&d0).to_degrees()
            );
        }
    }
}
