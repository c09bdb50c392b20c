//! The boards' alignment to their segments and re-taking it from an N-pose without a restart
//! (the garment slipped, or was put on again): the last [`NPOSE_HISTORY_NS`] of estimates,
//! the wearer standing straight with the arms hanging, give every board's alignment again
//! (`fusion::body::alignment::npose`, headings from the torso's facing).

use fusion::body::{PerSegment, SEGMENT_COUNT};
use std::collections::VecDeque;

use fusion::body::alignment::still_pose;
use fusion::body::Segment;
use nalgebra::{UnitQuaternion, Vector3};
use protocol::SensorId;

/// Board orientations kept per segment for an N-pose re-take, ns.
pub const NPOSE_HISTORY_NS: u64 = 2_000_000_000;
/// A re-taken N-pose needs every board within this angle of its middle orientation over
/// [`NPOSE_HISTORY_NS`], degrees (a still board moved by up to 3.2° in the quaternion filter's first
/// seconds, `tests/npose_retake.rs`; walking moves them by tens).
pub const NPOSE_STILL_DEG: f32 = 5.0;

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

    /// Every board's alignment if the last [`NPOSE_HISTORY_NS`] were an N-pose held still;
    /// else why not.
    pub fn npose(&self) -> Result<PerSegment<UnitQuaternion<f32>>, String> {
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
        fusion::body::alignment::npose(&up, &boards).map_err(|e| e.to_string())
    }
}
