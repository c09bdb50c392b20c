//! A recording's orientation estimates as body frames: one frame per garment tick at each
//! estimate's acquisition time, the boards' mountings (and recorded N-pose re-takes) removed,
//! and the figure placed on the floor.

use anyhow::{bail, Context, Result};
use fusion::body::{Body, BodyDimensions, Joint, Segment};
use fusion::body::{PerSegment, SEGMENT_COUNT};
use nalgebra::UnitQuaternion;

use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::figure::{rest_orientation, Figure, Placed};
use tier2_recording::reader::Recording;

use crate::alignments::Alignments;

/// sensor it came from, if known yet.
pub type FrameSegments = PerSegment<Option<(UnitQuaternion<f32>, u8)>>;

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
        let Some(seg) = Segment::from_name(&track.segment) else {
            bail!(
                "{file}: sensor {id}'s orientation messages name an unknown segment {:?}",
                track.segment
            );
        };
        if track.samples.is_empty() {
            continue;
        }
        tracks.push((id, seg, &track.samples));
    }
    let driver = tracks
        .iter()
        .find(|t| t.1 == Segment::Torso)
        .or(tracks.first())
        .context("no sensor has orientation samples")?;
    let times: Vec<u64> = driver.2.iter().map(|s| s.t_ns).collect();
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
    let alignments = Alignments::of(rec, config);
    let mut next = vec![0usize; tracks.len()];
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let t = t0 + k as u64 * frame_ns;
        let mut f: FrameSegments = [None; SEGMENT_COUNT];
        for (j, (id, seg, samples)) in tracks.iter().enumerate() {
            while next[j] < samples.len() && samples[next[j]].t_ns <= t {
                next[j] += 1;
            }
            if next[j] > 0 {
                let sample = samples[next[j] - 1];
                // The alignment in force when the estimate was made.
                let segment = alignments.segment(*id, sample.t_ns, &sample.board);
                f[seg.index()] = Some((segment, *id));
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

/// The joint positions of one frame (ENU, from the torso centre); missing segments at rest.
pub fn frame_pose(
    f: &PerSegment<Option<(UnitQuaternion<f32>, u8)>>,
    body: &Body,
) -> fusion::body::Pose {
    let q: PerSegment<UnitQuaternion<f32>> =
        core::array::from_fn(|s| f[s].map_or(rest_orientation(Segment::ALL[s]), |(q, _)| q));
    body.pose(&q)
}

pub(super) fn joint_name(j: Joint) -> &'static str {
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
