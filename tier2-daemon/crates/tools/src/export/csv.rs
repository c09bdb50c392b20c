//! The tidy CSV: one row per segment per frame, with its joints' positions and angles.

use std::io::Write;

use anyhow::Result;
use fusion::body::{Body, BodyDimensions, Joint, Segment};

use super::frames::{frame_pose, joint_name, place, Frames};
use crate::progress::Progress;

/// The CSV header: units as name suffixes (`_s`, `_m`; quaternion components are unitless).
pub const CSV_HEADER: &str =
    "t_s,segment,sensor,acquired_s,held,qw,qx,qy,qz,start_joint,start_x_m,start_y_m,\
     start_z_m,end_joint,end_x_m,end_y_m,end_z_m,joint,sequence,flexion_deg,adduction_deg,\
     rotation_deg,plane_of_elevation_deg,elevation_deg,axial_rotation_deg,inclination_deg";

/// The joint-angle cells of a segment's row (module docs), without the leading comma.
fn angle_cells(s: Segment, a: Option<&fusion::body::JointAngles>) -> String {
    let (joint, kind) = match s {
        Segment::Torso => ("torso", 0),
        Segment::LeftUpperArm => ("left_shoulder", 1),
        Segment::RightUpperArm => ("right_shoulder", 1),
        Segment::LeftForearm => ("left_elbow", 2),
        Segment::RightForearm => ("right_elbow", 2),
        Segment::LeftThigh => ("left_hip", 2),
        Segment::RightThigh => ("right_hip", 2),
        Segment::LeftShin => ("left_knee", 2),
        Segment::RightShin => ("right_knee", 2),
    };
    let sequence = ["", "Y-X-Y", "Z-X-Y"][kind];
    let Some(a) = a else {
        return format!("{joint},{sequence},,,,,,,");
    };
    let deg = |v: f32| format!("{:.3}", v.to_degrees());
    let side = usize::from(matches!(
        s,
        Segment::RightUpperArm | Segment::RightForearm | Segment::RightThigh | Segment::RightShin
    ));
    match s {
        Segment::Torso => format!("{joint},,,,,,,,{}", deg(a.torso_inclination)),
        Segment::LeftUpperArm | Segment::RightUpperArm => {
            let sh = a.shoulders[side];
            format!(
                "{joint},{sequence},,,,{},{},{},",
                deg(sh.plane_of_elevation),
                deg(sh.elevation),
                deg(sh.axial_rotation)
            )
        }
        _ => {
            let h = match s {
                Segment::LeftForearm | Segment::RightForearm => a.elbows[side],
                Segment::LeftThigh | Segment::RightThigh => a.hips[side],
                _ => a.knees[side],
            };
            format!(
                "{joint},{sequence},{},{},{},,,,",
                deg(h.flexion),
                deg(h.adduction),
                deg(h.rotation)
            )
        }
    }
}

/// Write the tidy CSV of `frames`.
pub fn write_csv(out: &mut dyn Write, frames: &Frames, d: &BodyDimensions) -> Result<()> {
    writeln!(out, "{}", CSV_HEADER)?;
    let body = Body::new(*d);
    let placed = place(frames, d);
    let progress = Progress::bar(frames.segments.len() as u64, "writing CSV");
    for (k, f) in frames.segments.iter().enumerate() {
        if k % 256 == 0 {
            progress.set_position(k as u64);
        }
        let pose = frame_pose(f, &body);
        let c = placed[k].torso_center;
        let at = |j: Joint| {
            let p = pose.joint(j);
            [p[0] + c.x, p[1] + c.y, p[2] + c.z]
        };
        let t = k as f64 * frames.frame_time;
        for s in Segment::ALL {
            let Some(shown) = f[s.index()] else {
                continue;
            };
            let (q, id) = (shown.orientation, shown.sensor);
            let acquired = shown.acquired_ns.saturating_sub(frames.t0_ns) as f64 * 1e-9;
            let (a, b) = s.joints().unwrap_or((Joint::Pelvis, Joint::Neck));
            let (pa, pb) = (at(a), at(b));
            writeln!(
                out,
                "{t:.6},{},{id},{acquired:.6},{},{:.6},{:.6},{:.6},{:.6},{},{:.5},{:.5},{:.5},{},{:.5},{:.5},{:.5},{}",
                s.name(),
                u8::from(shown.held),
                q.w,
                q.i,
                q.j,
                q.k,
                joint_name(a),
                pa[0],
                pa[1],
                pa[2],
                joint_name(b),
                pb[0],
                pb[1],
                pb[2],
                angle_cells(s, placed[k].angles.as_ref())
            )?;
        }
    }
    progress.finish();
    Ok(())
}
