//! `tier2 export bvh|csv FILE.mcap --out FILE`: a recording's per-sensor orientations as a
//! Biovision Hierarchy (BVH) animation or a tidy CSV; `tier2 export raw` its bridge bytes as a
//! raw capture ([`raw`]).
//!
//! # Frames
//! Evenly spaced frames at the rate of the fastest sensor's orientation messages (60 Hz from
//! the garment), from the first estimate. Each estimate is in exactly one frame, the one nearest
//! its acquisition time (the message's `timestamp`), in order; a frame with no new estimate of a
//! segment holds its last one, and segments the recording lacks stay in the rest pose
//! ([`frames`] says what is not one-to-one, [`FrameStats`] counts it). A segment's orientation
//! is its sensor's board orientation with its alignment to the segment removed, as the daemon
//! removed it: the
//! alignments the recording carries on `/body/calibration` — the one in force at the start,
//! and each N-pose re-take from its time on —; `--config`'s mountings (or its calibration's
//! body alignment) for a recording without them. A `--config` whose calibration carries a body
//! alignment (`tier2 calibrate body`, e.g. made afterwards from this very recording) replaces
//! the start's; re-takes recorded later still apply from their time on.
//!
//! # BVH
//! HIERARCHY: `Pelvis` (ROOT, the torso's rotation, 6 channels) with children `Neck` (end of
//! the torso, no motion of its own), `LeftShoulder`→`LeftElbow`, `RightShoulder`→`RightElbow`,
//! `LeftHip`→`LeftKnee`, `RightHip`→`RightKnee`; each joint carries the rotation of the segment
//! that starts at it (LeftShoulder: the left upper arm; LeftElbow: the left forearm; …) and its
//! child's OFFSET is that segment's configured length ([`BodyDimensions`]); shoulders are
//! `shoulder_width/2` either side of the neck and `torso_length` above the pelvis, hips
//! `hip_width/2` either side of it. Rest pose (all channels zero): standing on the floor
//! (the root's OFFSET is the leg length plus the ankle's height above the sole,
//! [`tier2_pipeline::figure::ankle_height`]), limbs hanging.
//! Units: metres (Blender's importer: scale 1). Frame Time: a whole number of frames per
//! second when the garment's rate is one, written to ten decimals.
//!
//! Axes, Y up as Blender's BVH importer expects (its defaults: forward −Z, up Y): BVH
//! `X = east`, `Y = up`, `Z = −north` (south) — a proper rotation of ENU. The rest pose faces
//! north (BVH −Z), the wearer's right is +X. Rotation channels are `Zrotation Xrotation
//! Yrotation` everywhere: the local rotation is `Rz·Rx·Ry` (degrees), each joint's relative to
//! its parent's. Root position: the pelvis over the floor (floor Y = 0), placed from the legs
//! frame by frame ([`tier2_pipeline::figure::Figure`]: the stance foot held where it landed), so the
//! figure walks across the room; a frame lacking a segment stands at the rest height.
//!
//! # CSV
//! Long format, one row per frame and segment:
//! `t_s,segment,sensor,acquired_s,held,qw,qx,qy,qz,start_joint,start_x_m,start_y_m,start_z_m,end_joint,end_x_m,
//! end_y_m,end_z_m,joint,sequence,flexion_deg,adduction_deg,rotation_deg,plane_of_elevation_deg,
//! elevation_deg,axial_rotation_deg,inclination_deg` (units as suffixes) — time (s from the
//! recording's first frame), the shown estimate's acquisition time (s, same zero) and whether
//! an earlier frame showed it already (`held`, 0/1), the segment's orientation (segment frame → ENU, scalar first: the
//! board's with the calibrated alignment removed) and the positions (ENU, m, floor z = 0, the
//! figure placed from the legs) of the joints it spans, from the stick figure of sec. 4.8
//! ([`fusion::body::Body`]); then the ISB angles of the joint the segment hangs from
//! (`fusion::body::isb`; the upper arm's row: the shoulder, `Y-X-Y`, plane of elevation,
//! elevation, axial rotation; forearm: elbow, thigh: hip, shin: knee, `Z-X-Y`, flexion,
//! adduction — the elbow's carrying angle —, rotation; torso: its inclination from the
//! vertical), empty when a segment of the frame is missing.

mod bvh;
mod csv;
mod frames;
pub mod raw;

pub use crate::alignments::START_SOURCE;
pub use bvh::{bvh_skeleton, enu_to_bvh, write_bvh, zxy_degrees, BvhJoint};
pub use csv::{write_csv, CSV_HEADER};
pub use frames::{
    frame_pose, frames, nominal_frame_time, place, times_from_start, FrameSegment, FrameSegments,
    FrameStats, Frames, FRAMES_PER_ESTIMATE, MAX_FRAMES, MIN_FRAME_ALLOWANCE, MOST_LATE_FRAMES,
};
pub use tier2_pipeline::figure::rest_orientation;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use tier2_pipeline::config::SuitConfig;
use tier2_recording::reader::Want;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// Biovision Hierarchy animation.
    Bvh,
    /// Tidy CSV (long format).
    Csv,
    /// The bridge bytes (`/raw`) as a raw capture, for `tier2 decode` ([`raw`]).
    Raw,
}

/// One frame: per segment (by [`Segment::index`]) its orientation (segment → ENU) and the
/// `tier2 export`: read `input`, write `out` in `format`.
///
/// With `truth`, the simulation's ground truth (`/truth/sensor/N/orientation`) is exported
/// instead of the estimates, e.g. to compare the two in Blender. `suit` picks one suit of a
/// studio's recording.
pub fn export(
    format: ExportFormat,
    input: &Path,
    out: &Path,
    config: Option<&PathBuf>,
    truth: bool,
    suit: Option<&str>,
) -> Result<Frames> {
    if format == ExportFormat::Raw {
        // Bytes, not frames: `raw::export_raw` says what it wrote.
        bail!("`export raw` writes captures, not frames (raw::export_raw)");
    }
    let config = match config {
        Some(p) => SuitConfig::load(p)?,
        None => SuitConfig::default(),
    };
    let mut rec = crate::progress::read_recording(
        input,
        Want {
            orientation: !truth,
            truth,
            // The truth's boards sit as configured; the recorded alignments are the estimates'.
            calibration: !truth,
            suit: suit.map(str::to_string),
            ..Want::default()
        },
    )?;
    if truth {
        if rec.truth.is_empty() {
            bail!(
                "{} has no /truth/sensor/N/orientation messages (only simulations record \
                 truth)",
                input.display()
            );
        }
        rec.orientation = std::mem::take(&mut rec.truth);
    }
    let frames = frames(&rec, &config)?;
    let mut w = tier2_recording::atomic_file::Output::create(out)?;
    match format {
        ExportFormat::Bvh => write_bvh(&mut w, &frames, &config.body),
        ExportFormat::Csv => write_csv(&mut w, &frames, &config.body),
        ExportFormat::Raw => Ok(()),
    }
    .with_context(|| format!("cannot write {}", out.display()))?;
    w.commit()?;
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fusion::body::SEGMENT_COUNT;
    use fusion::body::{Body, BodyDimensions, Joint};
    use nalgebra::{UnitQuaternion, Vector3};

    #[test]
    fn bvh_rest_pose_stands_on_the_floor() {
        let d = BodyDimensions::default();
        let joints = bvh_skeleton(&d);
        // Rest positions: OFFSETs summed down each chain; the lowest point is the floor (y 0).
        let mut at = vec![[0.0f32; 3]; joints.len()];
        let mut lowest = f32::MAX;
        for (i, j) in joints.iter().enumerate() {
            let base = j.parent.map_or([0.0; 3], |p| at[p]);
            at[i] = [0, 1, 2].map(|k| base[k] + j.offset[k]);
            lowest = lowest.min(at[i][1]);
            if let Some(e) = j.end_site {
                lowest = lowest.min(at[i][1] + e[1]);
            }
        }
        // The ankles (the chains' ends) stand the ankle's height above the soles on the floor.
        let ankle = tier2_pipeline::figure::ankle_height(&d);
        assert!((lowest - ankle).abs() < 1e-6, "ankles at {lowest} m");
    }

    #[test]
    fn frame_time_is_a_whole_rate_when_the_garment_ticks_at_one() {
        assert_eq!(nominal_frame_time(16_667_000), 1.0 / 60.0);
        assert_eq!(nominal_frame_time(16_660_000), 1.0 / 60.0);
        let odd = nominal_frame_time(3_500_000); // 285.714 Hz
        assert!((odd - 3.5e-3).abs() < 1e-12);
        let mut text = Vec::new();
        let frames = Frames {
            frame_time: 1.0 / 60.0,
            t0_ns: 0,
            segments: vec![[None; SEGMENT_COUNT]],
            stats: FrameStats::default(),
        };
        write_bvh(&mut text, &frames, &BodyDimensions::default()).unwrap();
        let text = String::from_utf8(text).unwrap();
        let line = text.lines().find(|l| l.starts_with("Frame Time:")).unwrap();
        let t: f64 = line["Frame Time:".len()..].trim().parse().unwrap();
        assert!((1.0 / t - 60.0).abs() < 1e-6, "{line}");
    }

    #[test]
    fn zxy_round_trip() {
        for (z, x, y) in [
            (10.0f32, 20.0f32, 30.0f32),
            (-170.0, 45.0, 100.0),
            (0.0, -80.0, 5.0),
        ] {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), z.to_radians())
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), x.to_radians())
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), y.to_radians());
            let a = zxy_degrees(&q);
            assert!((a[0] - z).abs() < 1e-3 && (a[1] - x).abs() < 1e-3 && (a[2] - y).abs() < 1e-3);
        }
    }

    #[test]
    fn rest_frames_are_the_standing_figure() {
        let m = enu_to_bvh();
        // Up is BVH +Y, north is BVH −Z.
        assert!((m * Vector3::z() - Vector3::y()).norm() < 1e-6);
        assert!((m * Vector3::y() + Vector3::z()).norm() < 1e-6);
        let body = Body::default();
        let pose = frame_pose(&[None; SEGMENT_COUNT], &body);
        let d = body.dims;
        let wrist = pose.joint(Joint::LeftWrist);
        // Hanging straight down from the left (west) shoulder.
        assert!((wrist[0] + d.shoulder_width / 2.0).abs() < 1e-5);
        assert!((wrist[2] - (d.torso_length / 2.0 - d.upper_arm - d.forearm)).abs() < 1e-5);
    }
}
