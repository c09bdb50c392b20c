//! A small BVH reader for the export tests: the hierarchy, the frames, and forward kinematics
//! in the file's own axes (what Blender's importer computes).

use std::collections::BTreeMap;

/// A parsed joint: name, parent, offset, channel count, end site offset.
pub type BvhJoint = (String, Option<usize>, [f64; 3], usize, Option<[f64; 3]>);

/// A small BVH parser: joints, frames.
#[derive(Debug)]
pub struct Bvh {
    pub joints: Vec<BvhJoint>,
    pub frame_time: f64,
    pub frames: Vec<Vec<f64>>,
}

pub fn parse_bvh(text: &str) -> Bvh {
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

pub type M3 = [[f64; 3]; 3];

pub fn mul(a: &M3, b: &M3) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

pub fn apply(a: &M3, v: [f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

pub fn rot(axis: usize, deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// World positions of every joint and end site (by joint name; end sites as `NAME/end`).
pub fn forward_kinematics(bvh: &Bvh, frame: &[f64]) -> BTreeMap<String, [f64; 3]> {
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

/// The world rotation of every joint in `frame` (by joint index), the file's axes.
pub fn world_rotations(bvh: &Bvh, frame: &[f64]) -> Vec<M3> {
    let mut out: Vec<M3> = Vec::new();
    let mut i = 0;
    for (_, parent, _, channels, _) in &bvh.joints {
        let zxy = &frame[i + channels - 3..i + channels];
        i += channels;
        let local = mul(&mul(&rot(2, zxy[0]), &rot(0, zxy[1])), &rot(1, zxy[2]));
        out.push(match parent {
            Some(p) => mul(&out[*p], &local),
            None => local,
        });
    }
    out
}
