//! BVH: the skeleton in the wearer's proportions (Blender's axes: Y up) and one line of
//! channels per frame.

use fusion::body::PerSegment;
use std::io::Write;

use anyhow::Result;
use fusion::body::{BodyDimensions, Segment};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use tier2_pipeline::figure::{ankle_height, rest_orientation};

use super::frames::{place, Frames};
use crate::progress::Progress;

/// ENU → BVH (X east, Y up, Z south).
pub fn enu_to_bvh() -> UnitQuaternion<f32> {
    let m = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// One joint of the exported hierarchy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhJoint {
    /// Name.
    pub name: &'static str,
    /// Parent index (`None` for the root).
    pub parent: Option<usize>,
    /// OFFSET from the parent, BVH axes, m.
    pub offset: [f32; 3],
    /// The segment whose rotation it carries.
    pub segment: Option<Segment>,
    /// End Site offset, if the joint ends a chain.
    pub end_site: Option<[f32; 3]>,
}

/// The hierarchy for `d` (see the module docs), parents before children.
pub fn bvh_skeleton(d: &BodyDimensions) -> Vec<BvhJoint> {
    let (l, w, wh) = (d.torso_length, d.shoulder_width / 2.0, d.hip_width / 2.0);
    let j = |name, parent, offset, segment, end_site| BvhJoint {
        name,
        parent,
        offset,
        segment,
        end_site,
    };
    vec![
        // The rest pose stands on the floor: the pelvis a leg's length above it.
        j(
            "Pelvis",
            None,
            [0.0, d.thigh + d.shin + ankle_height(d), 0.0],
            Some(Segment::Torso),
            None,
        ),
        j("Neck", Some(0), [0.0, l, 0.0], None, Some([0.0, 0.1, 0.0])),
        j(
            "LeftShoulder",
            Some(0),
            [-w, l, 0.0],
            Some(Segment::LeftUpperArm),
            None,
        ),
        j(
            "LeftElbow",
            Some(2),
            [0.0, -d.upper_arm, 0.0],
            Some(Segment::LeftForearm),
            Some([0.0, -d.forearm, 0.0]),
        ),
        j(
            "RightShoulder",
            Some(0),
            [w, l, 0.0],
            Some(Segment::RightUpperArm),
            None,
        ),
        j(
            "RightElbow",
            Some(4),
            [0.0, -d.upper_arm, 0.0],
            Some(Segment::RightForearm),
            Some([0.0, -d.forearm, 0.0]),
        ),
        j(
            "LeftHip",
            Some(0),
            [-wh, 0.0, 0.0],
            Some(Segment::LeftThigh),
            None,
        ),
        j(
            "LeftKnee",
            Some(6),
            [0.0, -d.thigh, 0.0],
            Some(Segment::LeftShin),
            Some([0.0, -d.shin, 0.0]),
        ),
        j(
            "RightHip",
            Some(0),
            [wh, 0.0, 0.0],
            Some(Segment::RightThigh),
            None,
        ),
        j(
            "RightKnee",
            Some(8),
            [0.0, -d.thigh, 0.0],
            Some(Segment::RightShin),
            Some([0.0, -d.shin, 0.0]),
        ),
    ]
}

/// `q = Rz(z)·Rx(x)·Ry(y)`: the angles (z, x, y), degrees.
pub fn zxy_degrees(q: &UnitQuaternion<f32>) -> [f32; 3] {
    let r = q.to_rotation_matrix();
    let m = r.matrix();
    let sx = m[(2, 1)].clamp(-1.0, 1.0);
    let x = sx.asin();
    let (z, y) = if sx.abs() < 0.999_999 {
        ((-m[(0, 1)]).atan2(m[(1, 1)]), (-m[(2, 0)]).atan2(m[(2, 2)]))
    } else {
        (m[(1, 0)].atan2(m[(0, 0)]), 0.0)
    };
    [z.to_degrees(), x.to_degrees(), y.to_degrees()]
}

fn fmt_v(v: [f32; 3]) -> String {
    format!("{:.6} {:.6} {:.6}", v[0], v[1], v[2])
}

/// Write the BVH animation of `frames`.
pub fn write_bvh(out: &mut dyn Write, frames: &Frames, d: &BodyDimensions) -> Result<()> {
    let joints = bvh_skeleton(d);
    let placed = place(frames, d);
    writeln!(out, "HIERARCHY")?;
    fn write_joint(
        out: &mut dyn Write,
        joints: &[BvhJoint],
        i: usize,
        depth: usize,
    ) -> std::io::Result<()> {
        let pad = "  ".repeat(depth);
        let j = &joints[i];
        if j.parent.is_none() {
            writeln!(out, "{pad}ROOT {}", j.name)?;
        } else {
            writeln!(out, "{pad}JOINT {}", j.name)?;
        }
        writeln!(out, "{pad}{{")?;
        writeln!(out, "{pad}  OFFSET {}", fmt_v(j.offset))?;
        if j.parent.is_none() {
            writeln!(
                out,
                "{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            )?;
        } else {
            writeln!(out, "{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")?;
        }
        for (c, _) in joints
            .iter()
            .enumerate()
            .filter(|(_, c)| c.parent == Some(i))
        {
            write_joint(out, joints, c, depth + 1)?;
        }
        if let Some(e) = j.end_site {
            writeln!(out, "{pad}  End Site")?;
            writeln!(out, "{pad}  {{")?;
            writeln!(out, "{pad}    OFFSET {}", fmt_v(e))?;
            writeln!(out, "{pad}  }}")?;
        }
        writeln!(out, "{pad}}}")
    }
    write_joint(out, &joints, 0, 0)?;
    writeln!(out, "MOTION")?;
    writeln!(out, "Frames: {}", frames.segments.len())?;
    // Ten decimals: 1/60 s written as 0.016667 reads back as 59.9988 fps.
    writeln!(out, "Frame Time: {:.10}", frames.frame_time)?;
    let m = enu_to_bvh();
    let mi = m.inverse();
    let rest: PerSegment<UnitQuaternion<f32>> = Segment::ALL.map(rest_orientation);
    let progress = Progress::bar(frames.segments.len() as u64, "writing BVH");
    let mut line = String::new();
    for (k, f) in frames.segments.iter().enumerate() {
        if k % 256 == 0 {
            progress.set_position(k as u64);
        }
        // World rotation from rest of each segment, BVH axes.
        let world: PerSegment<UnitQuaternion<f32>> = core::array::from_fn(|s| match f[s] {
            Some(seg) => m * seg.orientation * rest[s].inverse() * mi,
            None => UnitQuaternion::identity(),
        });
        let torso = world[0];
        let torso_enu = f[0].map_or(rest[0], |s| s.orientation);
        let pelvis = m
            * (placed[k].torso_center + torso_enu * Vector3::new(-d.torso_length / 2.0, 0.0, 0.0));
        line.clear();
        line.push_str(&format!("{:.6} {:.6} {:.6}", pelvis.x, pelvis.y, pelvis.z));
        for j in &joints {
            let w = j.segment.map_or(torso, |s| world[s.index()]);
            let parent = j
                .parent
                .map(|p| joints[p].segment.map_or(torso, |s| world[s.index()]))
                .unwrap_or_else(UnitQuaternion::identity);
            let local = if j.segment.is_some() {
                parent.inverse() * w
            } else {
                UnitQuaternion::identity()
            };
            let a = zxy_degrees(&local);
            line.push_str(&format!(" {:.4} {:.4} {:.4}", a[0], a[1], a[2]));
        }
        writeln!(out, "{line}")?;
    }
    progress.finish();
    Ok(())
}
