//! The boards' alignment to their segments and re-taking it from an N-pose without a restart
//! (the garment slipped, or was put on again): the last [`NPOSE_HISTORY_NS`] of estimates,
//! the wearer standing straight with the arms hanging, give every board's alignment again
//! (`fusion::body::alignment::npose`, headings from the torso's facing).
//!
//! The re-take makes whatever pose it is given the N-pose, so it first checks that the pose is
//! one: under the alignment in force, each segment's long axis must be within
//! [`NPOSE_SHAPE_DEG`] of vertical (up for the torso, down for the limbs) — [`npose_offsets`].
//! A forced re-take skips that check (not the stillness one) and its stage says so.

use fusion::body::{PerSegment, SEGMENT_COUNT};
use std::collections::VecDeque;

use fusion::body::alignment::{segment_axes, still_pose};
use fusion::body::Segment;
use nalgebra::{UnitQuaternion, Vector3};
use protocol::SensorId;

/// Board orientations kept per segment for an N-pose re-take, ns.
pub const NPOSE_HISTORY_NS: u64 = 2_000_000_000;
/// A re-taken N-pose needs every board within this angle of its middle orientation over
/// [`NPOSE_HISTORY_NS`], degrees (a still board moved by up to 3.2° in the quaternion filter's first
/// seconds, `tests/npose_retake.rs`; walking moves them by tens).
pub const NPOSE_STILL_DEG: f32 = 5.0;
/// A re-taken N-pose needs every segment's long axis within this angle of vertical under the
/// alignment in force, degrees. Measured (`cargo test -p tier2-daemon --test npose_retake
/// npose_offsets -- --nocapture`, seeds 1–10, square boards, 6 s in): a true N-pose (sim-bus
/// `BodyCalibrationPoses`, arms 3° out) gives at most 6.0° (4.0° 10 s in, the filters' tilt
/// settled); standing with the arms 8° out and the elbows 10° bent (`StillPose`) gives the
/// forearms 11.3° or more (upper arms 4.2–10.3°). 8° lies between, 2° above the one and 3.3°
/// below the other. A board that slipped by more than that across its segment needs a forced
/// re-take; a turn about the long axis (where sleeves turn) does not count.
pub const NPOSE_SHAPE_DEG: f32 = 8.0;

/// The alignment in force, as recorded on `/body/calibration`.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// When it is recorded, pipeline ns.
    pub t_ns: u64,
    /// When it took effect, pipeline ns.
    pub taken_at_ns: u64,
    /// Where it came from (`configuration`, `stdin`, `SIGUSR1`, `live view`).
    pub source: String,
    /// Its stages (`N-pose + T-pose + functional`, `N-pose (re-taken)`, …).
    pub stage: String,
    /// Each board's rotation to its segment.
    pub boards: Vec<BoardAlignment>,
}

/// One board's line in [`Alignment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardAlignment {
    /// The board.
    pub sensor: SensorId,
    /// Its segment.
    pub segment: Segment,
    /// Board axes in the segment frame.
    pub board_to_segment: UnitQuaternion<f32>,
    /// How far it moved at this re-take, degrees (0 otherwise).
    pub change_deg: f32,
}

/// Where the alignment in force came from and when it was last recorded.
#[derive(Debug, Clone)]
pub(crate) struct AlignmentState {
    pub source: String,
    pub stage: String,
    /// When it took effect (`None`: at the first body frame).
    pub taken_ns: Option<u64>,
    /// When it was last recorded.
    pub recorded_ns: Option<u64>,
}

/// Each segment's recent board orientations (for a re-take).
#[derive(Debug, Clone, Default)]
pub(crate) struct PoseHistory {
    boards: PerSegment<VecDeque<(u64, UnitQuaternion<f32>)>>,
}

impl PoseHistory {
    /// Keep the board orientation of `segment` at `t_ns`, forgetting what is older than
    /// [`NPOSE_HISTORY_NS`].
    pub fn push(&mut self, segment: Segment, t_ns: u64, board: UnitQuaternion<f32>) {
        let h = &mut self.boards[segment.index()];
        h.push_back((t_ns, board));
        while h
            .front()
            .is_some_and(|f| t_ns.saturating_sub(f.0) > NPOSE_HISTORY_NS)
        {
            h.pop_front();
        }
    }

    /// Each board's still pose over the last [`NPOSE_HISTORY_NS`] (its up direction and middle
    /// orientation, by segment); why not, if a segment has too few estimates or moved.
    pub fn still(&self) -> Result<StillPoses, String> {
        let mut up = [Vector3::zeros(); SEGMENT_COUNT];
        let mut boards = [UnitQuaternion::identity(); SEGMENT_COUNT];
        for s in Segment::ALL {
            let h = &self.boards[s.index()];
            let name = s.name();
            let (Some(first), Some(last)) = (h.front(), h.back()) else {
                return Err(format!("no estimates of the {name} yet"));
            };
            if last.0 - first.0 < NPOSE_HISTORY_NS * 3 / 4 {
                return Err(format!(
                    "only {:.1} s of estimates of the {name}; stand still in the N-pose for {} s",
                    (last.0 - first.0) as f64 * 1e-9,
                    NPOSE_HISTORY_NS / 1_000_000_000
                ));
            }
            let orientations: Vec<UnitQuaternion<f32>> = h.iter().map(|(_, q)| *q).collect();
            let Some(pose) = still_pose(&orientations) else {
                return Err(format!("no estimates of the {name} yet"));
            };
            let moved = pose.moved.to_degrees();
            if moved > NPOSE_STILL_DEG {
                return Err(format!(
                    "the {name} moved by {moved:.1}° in the last {} s: stand still in the N-pose",
                    NPOSE_HISTORY_NS / 1_000_000_000
                ));
            }
            up[s.index()] = pose.up;
            boards[s.index()] = pose.middle;
        }
        Ok(StillPoses { up, boards })
    }
}

/// Every board over a still pose, by segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StillPoses {
    /// Up (ENU z) in board axes, summed over the pose.
    pub up: PerSegment<Vector3<f32>>,
    /// The middle orientation, board → ENU.
    pub boards: PerSegment<UnitQuaternion<f32>>,
}

impl StillPoses {
    /// Every board's alignment, taking this pose as the N-pose.
    pub fn npose(&self) -> Result<PerSegment<UnitQuaternion<f32>>, String> {
        fusion::body::alignment::npose(&self.up, &self.boards).map_err(|e| e.to_string())
    }
}

/// How far a still pose is from the N-pose, per segment, degrees: the angle of the segment's
/// long axis (x, under `board_to_segment`, the alignment in force) from vertical — up for the
/// torso, down for the limbs. Rotation about the long axis and heading do not count: an
/// N-pose fixes neither.
pub fn npose_offsets(
    pose: &StillPoses,
    board_to_segment: &PerSegment<UnitQuaternion<f32>>,
) -> PerSegment<f32> {
    let mut off = [0.0; SEGMENT_COUNT];
    for s in Segment::ALL {
        let i = s.index();
        let x = segment_axes(&board_to_segment[i]).column(0).into_owned();
        let along = if s == Segment::Torso { x } else { -x };
        off[i] = along.angle(&pose.up[i]).to_degrees();
    }
    off
}

/// The offsets as a list, largest first (`left_forearm 13.1°, …`).
pub fn describe_offsets(offsets: &PerSegment<f32>) -> String {
    let mut order: Vec<Segment> = Segment::ALL.to_vec();
    order.sort_by(|a, b| offsets[b.index()].total_cmp(&offsets[a.index()]));
    order
        .iter()
        .map(|s| format!("{} {:.1}°", s.name(), offsets[s.index()]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Refuse a pose whose segments are not all within [`NPOSE_SHAPE_DEG`] of vertical, saying
/// by how much each is off.
pub fn check_npose_shape(offsets: &PerSegment<f32>) -> Result<(), String> {
    let over: Vec<Segment> = Segment::ALL
        .into_iter()
        .filter(|s| offsets[s.index()] > NPOSE_SHAPE_DEG)
        .collect();
    if over.is_empty() {
        return Ok(());
    }
    let names: Vec<&str> = over.iter().map(|s| s.name()).collect();
    Err(format!(
        "not an N-pose: {} more than {NPOSE_SHAPE_DEG}° from vertical (each segment's long axis \
         from vertical: {}); stand straight with the arms hanging and the elbows straight, or \
         force the re-take (stdin `npose force`, the live view's request {{\"force\": true}})",
        names.join(", "),
        describe_offsets(offsets)
    ))
}
