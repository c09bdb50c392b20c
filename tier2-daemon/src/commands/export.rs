//! `tier2 export bvh|csv FILE.mcap --out FILE`: a recording's per-sensor orientations as a
//! Biovision Hierarchy (BVH) animation or a tidy CSV.
//!
//! # Frames
//! One frame per body frame of the garment: the frame rate is the rate of the orientation
//! messages of the sensor that drives the figure (the torso's, or without one the lowest id),
//! and at each frame every segment takes its latest estimate at or before that time (segments
//! the recording lacks stay in the rest pose). A segment's orientation is its sensor's board
//! orientation with its alignment to the segment removed, as the daemon removed it: the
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
//! [`crate::figure::ankle_height`]), limbs hanging.
//! Units: metres (Blender's importer: scale 1). Frame Time: a whole number of frames per
//! second when the garment's rate is one, written to ten decimals.
//!
//! Axes, Y up as Blender's BVH importer expects (its defaults: forward −Z, up Y): BVH
//! `X = east`, `Y = up`, `Z = −north` (south) — a proper rotation of ENU. The rest pose faces
//! north (BVH −Z), the wearer's right is +X. Rotation channels are `Zrotation Xrotation
//! Yrotation` everywhere: the local rotation is `Rz·Rx·Ry` (degrees), each joint's relative to
//! its parent's. Root position: the pelvis over the floor (floor Y = 0), placed from the legs
//! frame by frame ([`crate::figure::Figure`]: the stance foot held where it landed), so the
//! figure walks across the room; a frame lacking a segment stands at the rest height.
//!
//! # CSV
//! Long format, one row per frame and segment:
//! `t_s,segment,sensor,qw,qx,qy,qz,start_joint,start_x_m,start_y_m,start_z_m,end_joint,end_x_m,
//! end_y_m,end_z_m,joint,sequence,flexion_deg,adduction_deg,rotation_deg,plane_of_elevation_deg,
//! elevation_deg,axial_rotation_deg,inclination_deg` (units as suffixes) — time (s from the
//! recording's first frame), the segment's orientation (segment frame → ENU, scalar first: the
//! board's with the calibrated alignment removed) and the positions (ENU, m, floor z = 0, the
//! figure placed from the legs) of the joints it spans, from the stick figure of sec. 4.8
//! ([`fusion::body::Body`]); then the ISB angles of the joint the segment hangs from
//! (`fusion::body::isb`; the upper arm's row: the shoulder, `Y-X-Y`, plane of elevation,
//! elevation, axial rotation; forearm: elbow, thigh: hip, shin: knee, `Z-X-Y`, flexion,
//! adduction — the elbow's carrying angle —, rotation; torso: its inclination from the
//! vertical), empty when a segment of the frame is missing.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use fusion::body::{Body, BodyDimensions, Joint, Segment};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::commands::progress::Progress;
use crate::config::{SuitConfig, SEGMENT_NAMES};
use crate::figure::{ankle_height, Figure, Placed};
use crate::recording::{self, Recording, Want};

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// Biovision Hierarchy animation.
    Bvh,
    /// Tidy CSV (long format).
    Csv,
}

/// One frame: per segment (by [`Segment::index`]) its orientation (segment → ENU) and the
/// sensor it came from, if known yet.
pub type FrameSegments = [Option<(UnitQuaternion<f32>, u8)>; 9];

/// The segments' orientations at evenly spaced frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    /// Frame period, s.
    pub frame_time: f64,
    /// Time of the first frame, ns.
    pub t0_ns: u64,
    /// Per frame, per segment (by [`Segment::index`]): segment → ENU, if known yet; and the
    /// sensor id it came from.
    pub segments: Vec<FrameSegments>,
}

/// Most frames an export makes (a day at 60 Hz).
pub const MAX_FRAMES: u64 = 24 * 3600 * 60;
/// Most frames per estimate of the driving sensor (the rest of a recording's frames repeat the
/// latest estimate through gaps; four per estimate allows gaps of three quarters of it).
pub const FRAMES_PER_ESTIMATE: u64 = 4;
/// Frames allowed beyond [`FRAMES_PER_ESTIMATE`] (a minute at 60 Hz).
pub const MIN_FRAME_ALLOWANCE: u64 = 3600;

pub use crate::figure::rest_orientation;

/// ENU → BVH (X east, Y up, Z south).
pub fn enu_to_bvh() -> UnitQuaternion<f32> {
    let m = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

fn segment_by_name(name: &str) -> Option<Segment> {
    SEGMENT_NAMES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| *s)
}

/// The frame period for a measured median spacing of `median_ns`: a whole number of frames
/// per second when the spacing is within 0.05 % of one (the garment ticks at a configured whole
/// rate; clock jitter must not make Blender read 59.998 fps), the measured period otherwise.
pub fn nominal_frame_time(median_ns: u64) -> f64 {
    let measured = median_ns as f64 * 1e-9;
    let rate = (1.0 / measured).round();
    if rate >= 1.0 && (measured * rate - 1.0).abs() <= 5e-4 {
        1.0 / rate
    } else {
        measured
    }
}

/// Shift every time of `rec` so its first orientation (estimate or truth) or figure is at 0:
/// recordings carry Unix times, the figures and `--at` count seconds into the recording.
pub fn times_from_start(rec: &mut Recording) {
    let tracks = rec.orientation.values().chain(rec.truth.values());
    let first = tracks
        .filter_map(|t| t.samples.first().map(|s| s.t_ns))
        .chain(rec.scene.first().map(|f| f.t_ns))
        .chain(rec.truth_scene.first().map(|f| f.t_ns))
        .min()
        .unwrap_or(0);
    let tracks = rec.orientation.values_mut().chain(rec.truth.values_mut());
    for s in tracks.flat_map(|t| t.samples.iter_mut()) {
        s.t_ns = s.t_ns.saturating_sub(first);
    }
    for c in &mut rec.calibration {
        c.t_ns = c.t_ns.saturating_sub(first);
    }
    for f in rec.scene.iter_mut().chain(rec.truth_scene.iter_mut()) {
        f.t_ns = f.t_ns.saturating_sub(first);
    }
}

/// Sensor `id`'s alignments over the recording (module docs), each as (from ns, segment ←
/// board inverse), in time order, the first from 0.
fn unmounts(rec: &Recording, config: &SuitConfig, id: u8) -> Vec<(u64, UnitQuaternion<f32>)> {
    let configured = protocol::SensorId::new(id)
        .and_then(|sid| config.placement(sid))
        .map(|p| p.board_to_segment)
        .unwrap_or_else(UnitQuaternion::identity);
    let mut out = vec![(0, configured.inverse())];
    for (k, c) in rec.calibration.iter().enumerate() {
        let start = k == 0 && c.source == START_SOURCE;
        if start && config.body_aligned() {
            continue;
        }
        if let Some(q) = c.sensors.get(&id) {
            // The start's alignment was in force from the first estimate on.
            out.push((if start { 0 } else { c.t_ns }, q.inverse()));
        }
    }
    out
}

/// `source` of the alignment a recording starts with (`/body/calibration`).
pub const START_SOURCE: &str = "configuration";

/// Resample a recording's estimates into body frames (see the module docs).
pub fn frames(rec: &Recording, config: &SuitConfig) -> Result<Frames> {
    let file = rec.path.display();
    if rec.orientation.is_empty() {
        bail!(
            "{file} has no /sensor/N/orientation messages (a recording made with \
             recording.packets only, or no sensor reported): nothing to export"
        );
    }
    // Sensor → segment, from the recording's own labels.
    let mut tracks = Vec::new();
    for (&id, track) in &rec.orientation {
        let Some(seg) = segment_by_name(&track.segment) else {
            bail!(
                "{file}: sensor {id}'s orientation messages name an unknown segment {:?}",
                track.segment
            );
        };
        if track.samples.is_empty() {
            continue;
        }
        tracks.push((id, seg, unmounts(rec, config, id), &track.samples));
    }
    let driver = tracks
        .iter()
        .find(|t| t.1 == Segment::Torso)
        .or(tracks.first())
        .context("no sensor has orientation samples")?;
    let times: Vec<u64> = driver.3.iter().map(|s| s.t_ns).collect();
    let (t0, t1) = (times[0], times[times.len() - 1]);
    let mut dts: Vec<u64> = times
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0)
        .collect();
    dts.sort_unstable();
    let median_ns = dts.get(dts.len() / 2).copied().unwrap_or(16_666_667).max(1);
    let frame_time = nominal_frame_time(median_ns);
    let frame_ns = ((frame_time * 1e9).round() as u64).max(1);
    let count = (t1 - t0) / frame_ns + 1;
    // A day of frames at the garment's rate, or frames far outnumbering the estimates (gaps
    // longer than the recording: four crafted timestamps can ask for 5 M frames, 0.6 GB of
    // CSV, from a file of a few hundred bytes): broken timestamps, not a recording.
    let most = (times.len() as u64)
        .saturating_mul(FRAMES_PER_ESTIMATE)
        .saturating_add(MIN_FRAME_ALLOWANCE)
        .min(MAX_FRAMES);
    if count > most {
        bail!(
            "{file}: sensor {}'s estimates span {:.0} s at {:.1} Hz ({count} frames, more than \
             {most}): the timestamps are not a recording's",
            driver.0,
            (t1 - t0) as f64 * 1e-9,
            1e9 / frame_ns as f64
        );
    }
    let count = count as usize;
    let mut next = vec![0usize; tracks.len()];
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let t = t0 + k as u64 * frame_ns;
        let mut f: FrameSegments = [None; 9];
        for (j, (id, seg, unmount, samples)) in tracks.iter().enumerate() {
            while next[j] < samples.len() && samples[next[j]].t_ns <= t {
                next[j] += 1;
            }
            if next[j] > 0 {
                let sample = samples[next[j] - 1];
                // The alignment in force when the estimate was made.
                let k = unmount.partition_point(|u| u.0 <= sample.t_ns).max(1);
                f[seg.index()] = Some((sample.board * unmount[k - 1].1, *id));
            }
        }
        out.push(f);
    }
    Ok(Frames {
        frame_time,
        t0_ns: t0,
        segments: out,
    })
}

/// The figure of every frame: joint angles and where it stands ([`Figure`]).
pub fn place(frames: &Frames, d: &BodyDimensions) -> Vec<Placed> {
    let mut figure = Figure::new(*d);
    let frame_ns = (frames.frame_time * 1e9).round() as u64;
    frames
        .segments
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let segs = f.map(|s| s.map(|(q, _)| q));
            figure.update(frames.t0_ns + k as u64 * frame_ns, &segs)
        })
        .collect()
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
    let rest: [UnitQuaternion<f32>; 9] = Segment::ALL.map(rest_orientation);
    let progress = Progress::bar(frames.segments.len() as u64, "writing BVH");
    let mut line = String::new();
    for (k, f) in frames.segments.iter().enumerate() {
        if k % 256 == 0 {
            progress.set_position(k as u64);
        }
        // World rotation from rest of each segment, BVH axes.
        let world: [UnitQuaternion<f32>; 9] = core::array::from_fn(|s| match f[s] {
            Some((q, _)) => m * q * rest[s].inverse() * mi,
            None => UnitQuaternion::identity(),
        });
        let torso = world[0];
        let torso_enu = f[0].map_or(rest[0], |(q, _)| q);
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

fn joint_name(j: Joint) -> &'static str {
    match j {
        Joint::Neck => "neck",
        Joint::Pelvis => "pelvis",
        Joint::LeftShoulder => "left_shoulder",
        Joint::LeftElbow => "left_elbow",
        Joint::LeftWrist => "left_wrist",
        Joint::RightShoulder => "right_shoulder",
        Joint::RightElbow => "right_elbow",
        Joint::RightWrist => "right_wrist",
        Joint::LeftHip => "left_hip",
        Joint::LeftKnee => "left_knee",
        Joint::LeftAnkle => "left_ankle",
        Joint::RightHip => "right_hip",
        Joint::RightKnee => "right_knee",
        Joint::RightAnkle => "right_ankle",
    }
}

/// The joint positions of one frame (ENU, from the torso centre); missing segments at rest.
pub fn frame_pose(f: &[Option<(UnitQuaternion<f32>, u8)>; 9], body: &Body) -> fusion::body::Pose {
    let q: [UnitQuaternion<f32>; 9] =
        core::array::from_fn(|s| f[s].map_or(rest_orientation(Segment::ALL[s]), |(q, _)| q));
    body.pose(&q)
}

/// The CSV header: units as name suffixes (`_s`, `_m`; quaternion components are unitless).
pub const CSV_HEADER: &str = "t_s,segment,sensor,qw,qx,qy,qz,start_joint,start_x_m,start_y_m,\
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
            let Some((q, id)) = f[s.index()] else {
                continue;
            };
            let (a, b) = s.joints().unwrap_or((Joint::Pelvis, Joint::Neck));
            let (pa, pb) = (at(a), at(b));
            writeln!(
                out,
                "{t:.6},{},{id},{:.6},{:.6},{:.6},{:.6},{},{:.5},{:.5},{:.5},{},{:.5},{:.5},{:.5},{}",
                crate::config::segment_name(s),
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

/// `tier2 export`: read `input`, write `out` in `format`.
///
/// With `truth`, the simulation's ground truth (`/truth/sensor/N/orientation`) is exported
/// instead of the estimates, e.g. to compare the two in Blender.
pub fn export(
    format: ExportFormat,
    input: &Path,
    out: &Path,
    config: Option<&PathBuf>,
    truth: bool,
) -> Result<usize> {
    let config = match config {
        Some(p) => SuitConfig::load(p)?,
        None => SuitConfig::default(),
    };
    let mut rec = recording::read(
        input,
        Want {
            orientation: !truth,
            truth,
            // The truth's boards sit as configured; the recorded alignments are the estimates'.
            calibration: !truth,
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
    let mut w = crate::output::Output::create(out)?;
    match format {
        ExportFormat::Bvh => write_bvh(&mut w, &frames, &config.body),
        ExportFormat::Csv => write_csv(&mut w, &frames, &config.body),
    }
    .with_context(|| format!("cannot write {}", out.display()))?;
    w.commit()?;
    Ok(frames.segments.len())
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let ankle = crate::figure::ankle_height(&d);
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
            segments: vec![[None; 9]],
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
        let pose = frame_pose(&[None; 9], &body);
        let d = body.dims;
        let wrist = pose.joint(Joint::LeftWrist);
        // Hanging straight down from the left (west) shoulder.
        assert!((wrist[0] + d.shoulder_width / 2.0).abs() < 1e-5);
        assert!((wrist[2] - (d.torso_length / 2.0 - d.upper_arm - d.forearm)).abs() < 1e-5);
    }
}
