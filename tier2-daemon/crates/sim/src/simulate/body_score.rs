//! The body a run recorded, scored against truth (the worn whole-body motions): the boards'
//! alignment in use against the simulated mounts, the ISB joint angles of the figure the
//! pipeline records (`/body/joint_angles`, [`Figure`]: the same code on the same segments)
//! against the truth's, and the pelvis the legs placed against the true pelvis.

use fusion::body::{PerSegment, SEGMENT_COUNT};
use std::fmt::Write as _;

use fusion::body::{BodyDimensions, JointAngles, Segment};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use super::body::BODY_SCORE_FROM_S;
use super::joint_errors::{JointAngleErrors, Sums};
use tier2_pipeline::figure::Figure;

/// What `tier2 simulate` reports of the body (`body` in `--json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BodySummary {
    /// Where the boards' alignment to their segments came from (its stages, or the mountings
    /// as sewn).
    pub alignment: String,
    /// Rotation between the alignment in use and the true board-to-segment rotation, rms over
    /// the boards, °.
    pub mount_error_rms_deg: f64,
    /// Largest of those, °.
    pub mount_error_max_deg: f64,
    /// The figure's joint angles against truth (from [`BODY_SCORE_FROM_S`] on).
    #[serde(flatten)]
    pub joints: JointAngleErrors,
    /// The motions whose feet stand on the floor (`walk`, `exercises`; the others' truth
    /// slides its feet): the pelvis placed from the legs against the true one.
    pub pelvis: Option<PelvisScore>,
}

/// The pelvis placed from the legs against the true pelvis.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PelvisScore {
    /// Distance the true pelvis travelled over the floor, m.
    pub travel_m: f64,
    /// Horizontal distance between the placed and the true pelvis at the end, m.
    pub final_error_m: f64,
    /// Largest such distance, m.
    pub max_error_m: f64,
    /// RMS pelvis height error, m.
    pub height_rms_m: f64,
}

/// Accumulates a run's [`BodySummary`], one estimate at a time.
pub struct BodyScorer {
    figure: Figure,
    estimated: PerSegment<Option<UnitQuaternion<f32>>>,
    truth: PerSegment<Option<UnitQuaternion<f32>>>,
    sums: Sums,
    last_true: Option<Vector3<f64>>,
    travel: f64,
    final_error: f64,
    max_error: f64,
    height_sq: f64,
    placed: u64,
}

impl BodyScorer {
    /// A scorer of a figure of the configuration's proportions.
    pub fn new(dims: BodyDimensions) -> BodyScorer {
        BodyScorer {
            figure: Figure::new(dims),
            estimated: [None; SEGMENT_COUNT],
            truth: [None; SEGMENT_COUNT],
            sums: Sums::default(),
            last_true: None,
            travel: 0.0,
            final_error: 0.0,
            max_error: 0.0,
            height_sq: 0.0,
            placed: 0,
        }
    }

    /// One estimate of `segment` at `t_ns`: its estimated and true orientation (segment →
    /// ENU). On the torso's, the figure is placed as the pipeline places it and scored;
    /// `true_pelvis` (ENU m) is the truth at that instant.
    pub fn add(
        &mut self,
        segment: Segment,
        t_ns: u64,
        (estimated, truth): (UnitQuaternion<f32>, UnitQuaternion<f32>),
        true_pelvis: Vector3<f64>,
    ) {
        self.estimated[segment.index()] = Some(estimated);
        self.truth[segment.index()] = Some(truth);
        if segment != Segment::Torso {
            return;
        }
        let placed = self.figure.update(t_ns, &self.estimated);
        let (Some(angles), Some(root)) = (placed.angles, placed.root) else {
            return;
        };
        let Some(truth) = self.truth.iter().copied().collect::<Option<Vec<_>>>() else {
            return;
        };
        let Ok(truth) = <PerSegment<UnitQuaternion<f32>>>::try_from(truth) else {
            return;
        };
        if t_ns as f64 * 1e-9 >= BODY_SCORE_FROM_S {
            self.sums.add(&angles, &JointAngles::from_segments(&truth));
        }
        if let Some(l) = self.last_true {
            self.travel += (true_pelvis.xy() - l.xy()).norm();
        }
        self.last_true = Some(true_pelvis);
        let err = (root.pelvis.xy().cast::<f64>() - true_pelvis.xy()).norm();
        self.final_error = err;
        self.max_error = self.max_error.max(err);
        self.height_sq += (f64::from(root.pelvis.z) - true_pelvis.z).powi(2);
        self.placed += 1;
    }

    /// The summary, with the alignment's name and its per-board errors (°); the pelvis if the
    /// motion's feet stand on the floor.
    pub fn finish(
        self,
        alignment: String,
        mount_errors_deg: &[f64],
        feet_on_floor: bool,
    ) -> BodySummary {
        let n = mount_errors_deg.len().max(1) as f64;
        BodySummary {
            alignment,
            mount_error_rms_deg: (mount_errors_deg.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            mount_error_max_deg: mount_errors_deg.iter().copied().fold(0.0, f64::max),
            joints: self.sums.errors(),
            pelvis: feet_on_floor.then(|| PelvisScore {
                travel_m: self.travel,
                final_error_m: self.final_error,
                max_error_m: self.max_error,
                height_rms_m: (self.height_sq / self.placed.max(1) as f64).sqrt(),
            }),
        }
    }
}

impl BodySummary {
    /// The lines `tier2 simulate` prints under its table.
    pub fn table(&self) -> String {
        let mut t = String::new();
        writeln!(
            t,
            "body: alignment {}, {:.2}° rms from the true mounts ({:.2}° max)",
            self.alignment, self.mount_error_rms_deg, self.mount_error_max_deg
        )
        .ok();
        let j = &self.joints;
        writeln!(
            t,
            "joint angles, rms against truth (ISB): knee {:.2}°, hip {:.2}°, elbow {:.2}° flexion, \
             shoulder elevation {:.2}°, torso inclination {:.2}°",
            j.knee_flexion_deg,
            j.hip_flexion_deg,
            j.elbow_flexion_deg,
            j.shoulder_elevation_deg,
            j.torso_inclination_deg
        )
        .ok();
        if let Some(p) = &self.pelvis {
            writeln!(
                t,
                "pelvis from the legs: true pelvis travelled {:.1} m, placed {:.3} m off at the \
                 end ({:.3} m at most), height {:.3} m rms",
                p.travel_m, p.final_error_m, p.max_error_m, p.height_rms_m
            )
            .ok();
        }
        t
    }
}
