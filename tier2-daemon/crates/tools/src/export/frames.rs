//! A recording's orientation estimates as body frames, the boards' mountings (and recorded
//! N-pose re-takes) removed and the figure placed on the floor. Frames are evenly spaced at
//! the fastest sensor's rate from the first estimate; each estimate is in exactly one frame,
//! the one nearest its acquisition time (the message's own `timestamp`, not when it was
//! logged), in order; a frame without a new estimate of a segment holds its last one, marked
//! as held ([`FrameStats`] counts what was not one-to-one).

use anyhow::{bail, Result};
use fusion::body::{Body, BodyDimensions, Joint, Segment};
use fusion::body::{PerSegment, SEGMENT_COUNT};
use nalgebra::UnitQuaternion;

use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::figure::{rest_orientation, Figure, Placed};
use tier2_recording::reader::{OrientationSample, Recording};

use crate::alignments::Alignments;

/// One segment in one frame: the estimate it shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSegment {
    /// Segment → ENU (the board's orientation with its alignment removed).
    pub orientation: UnitQuaternion<f32>,
    /// The sensor it came from.
    pub sensor: u8,
    /// The estimate's acquisition time, ns (on the recording's clock).
    pub acquired_ns: u64,
    /// The estimate was shown in an earlier frame already: this frame holds it (a sensor
    /// slower than the frames, or a gap in its estimates).
    pub held: bool,
}

/// Per segment (by [`Segment::index`]) the estimate a frame shows, if the segment has been
/// seen yet.
pub type FrameSegments = PerSegment<Option<FrameSegment>>;

/// What placing the estimates on frames did (each estimate is in exactly one frame, unless
/// counted here).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameStats {
    /// Estimates placed.
    pub estimates: usize,
    /// Estimates stamped with the same acquisition time as the one before them (the first
    /// packets of a session, which arrive together before the sensor's clock is anchored):
    /// the later one of such a pair is shown, the earlier never.
    pub same_instant: usize,
    /// Estimates that came more than a frame faster than the frames (a sensor clock faster than
    /// the frame rate, by its ppm): shown in the frame of their successor's slot, so the
    /// earlier is never shown.
    pub merged: usize,
    /// Frames of a segment holding an estimate shown before (see [`FrameSegment::held`]).
    pub held: usize,
}

/// The segments' orientations at evenly spaced frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    /// Frame period, s.
    pub frame_time: f64,
    /// Time of the first frame, ns.
    pub t0_ns: u64,
    /// Per frame, per segment: the estimate it shows.
    pub segments: Vec<FrameSegments>,
    /// How the estimates were placed.
    pub stats: FrameStats,
}

/// Most frames an export makes (a day at 60 Hz).
pub const MAX_FRAMES: u64 = 24 * 3600 * 60;
/// Most frames per estimate of the fastest sensor (the rest of a recording's frames hold the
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

/// The median spacing of distinct times, ns.
fn median_spacing(samples: &[OrientationSample]) -> Option<u64> {
    let mut dts: Vec<u64> = samples
        .windows(2)
        .map(|w| w[1].t_ns - w[0].t_ns)
        .filter(|d| *d > 0)
        .collect();
    dts.sort_unstable();
    dts.get(dts.len() / 2).copied()
}

/// How late an estimate may be shown, in frames: one nearest the same frame as its
/// predecessor (clock jitter) moves to the next frame if that is at most this late for it.
pub const MOST_LATE_FRAMES: f64 = 0.75;

/// Each estimate's frame, in acquisition order, never two in one: the frame nearest its
/// acquisition time, or the one after its predecessor's when both are nearest the same (clock
/// jitter) and that is at most [`MOST_LATE_FRAMES`] late. Otherwise — the same instant as its
/// predecessor, or a frame too late — it takes its predecessor's frame and the predecessor is
/// not shown (counted in `stats`).
fn slots(
    samples: &[OrientationSample],
    t0: u64,
    frame_ns: u64,
    stats: &mut FrameStats,
) -> Vec<Option<usize>> {
    let mut out: Vec<Option<usize>> = Vec::with_capacity(samples.len());
    let mut prev: Option<(usize, usize, u64)> = None; // (index, slot, time)
    for (i, s) in samples.iter().enumerate() {
        let since = s.t_ns.saturating_sub(t0);
        let nearest = ((since + frame_ns / 2) / frame_ns) as usize;
        let slot = match prev {
            None => nearest,
            Some((_, slot, _)) if nearest > slot => nearest,
            Some((p, slot, t)) => {
                let late = ((slot + 1) as f64 * frame_ns as f64 - since as f64) / frame_ns as f64;
                if s.t_ns != t && late <= MOST_LATE_FRAMES {
                    slot + 1
                } else {
                    if s.t_ns == t {
                        stats.same_instant += 1;
                    } else {
                        stats.merged += 1;
                    }
                    out[p] = None;
                    slot
                }
            }
        };
        out.push(Some(slot));
        prev = Some((i, slot, s.t_ns));
    }
    stats.estimates += samples.len();
    out
}

/// Place a recording's estimates on body frames (see the module docs).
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
    if tracks.is_empty() {
        bail!("{file}: no sensor has orientation samples");
    }
    // The frames run at the fastest sensor's rate, so no sensor's estimates outnumber them.
    let (fastest, median_ns) = tracks
        .iter()
        .filter_map(|t| median_spacing(t.2).map(|m| (t.0, m)))
        .min_by_key(|t| t.1)
        .unwrap_or((tracks[0].0, 16_666_667));
    let frame_time = nominal_frame_time(median_ns.max(1));
    let frame_ns = ((frame_time * 1e9).round() as u64).max(1);
    let t0 = tracks.iter().map(|t| t.2[0].t_ns).min().unwrap_or(0);
    let t1 = tracks
        .iter()
        .map(|t| t.2[t.2.len() - 1].t_ns)
        .max()
        .unwrap_or(t0);
    let count = (t1 - t0 + frame_ns / 2) / frame_ns + 1;
    // A day of frames at the garment's rate, or frames far outnumbering the estimates (gaps
    // longer than the recording: four crafted timestamps can ask for 5 M frames, 0.6 GB of
    // CSV, from a file of a few hundred bytes): broken timestamps, not a recording.
    let most_estimates = tracks.iter().map(|t| t.2.len()).max().unwrap_or(0) as u64;
    let most = most_estimates
        .saturating_mul(FRAMES_PER_ESTIMATE)
        .saturating_add(MIN_FRAME_ALLOWANCE)
        .min(MAX_FRAMES);
    if count > most {
        bail!(
            "{file}: the estimates span {:.0} s at {:.1} Hz (sensor {fastest}'s rate; {count} \
             frames, more than {most}): the timestamps are not a recording's",
            (t1 - t0) as f64 * 1e-9,
            1e9 / frame_ns as f64
        );
    }
    let alignments = Alignments::of(rec, config);
    let mut stats = FrameStats::default();
    let placed: Vec<Vec<Option<usize>>> = tracks
        .iter()
        .map(|t| slots(t.2, t0, frame_ns, &mut stats))
        .collect();
    let count = placed.iter().flatten().flatten().max().map_or(1, |k| k + 1);
    let mut out: Vec<FrameSegments> = vec![[None; SEGMENT_COUNT]; count];
    for ((id, seg, samples), slots) in tracks.iter().zip(&placed) {
        let mut next = slots
            .iter()
            .zip(samples.iter())
            .filter_map(|(k, s)| k.map(|k| (k, s)))
            .peekable();
        let mut shown: Option<FrameSegment> = None;
        for (k, frame) in out.iter_mut().enumerate() {
            match next.peek() {
                Some(&(slot, s)) if slot == k => {
                    shown = Some(FrameSegment {
                        // The alignment in force when the estimate was made.
                        orientation: alignments.segment(*id, s.t_ns, &s.board),
                        sensor: *id,
                        acquired_ns: s.t_ns,
                        held: false,
                    });
                    next.next();
                }
                _ => {
                    if let Some(h) = &mut shown {
                        h.held = true;
                        stats.held += 1;
                    }
                }
            }
            frame[seg.index()] = shown;
        }
    }
    Ok(Frames {
        frame_time,
        t0_ns: t0,
        segments: out,
        stats,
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
            let segs = f.map(|s| s.map(|s| s.orientation));
            figure.update(frames.t0_ns + k as u64 * frame_ns, &segs)
        })
        .collect()
}

/// The joint positions of one frame (ENU, from the torso centre); missing segments at rest.
pub fn frame_pose(f: &FrameSegments, body: &Body) -> fusion::body::Pose {
    let q: PerSegment<UnitQuaternion<f32>> =
        core::array::from_fn(|s| f[s].map_or(rest_orientation(Segment::ALL[s]), |s| s.orientation));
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
