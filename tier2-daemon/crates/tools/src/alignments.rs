//! The boards' alignment to their segments over a recording, as export and plot take a board
//! to its segment: the configured mounting (or, when the configuration carries a body
//! calibration, the alignment the recording starts with), then every N-pose re-take recorded
//! on `/body/calibration` from the time it took effect.

use std::collections::BTreeMap;

use fusion::body::alignment::segment_orientation;
use nalgebra::UnitQuaternion;
use tier2_pipeline::config::SuitConfig;
use tier2_recording::reader::Recording;

/// `source` of the alignment a recording starts with (`/body/calibration`).
pub const START_SOURCE: &str = "configuration";

/// Each sensor's `board_to_segment` over time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Alignments {
    /// Per sensor id: (from ns, board_to_segment), in time order, the first from 0.
    by_sensor: BTreeMap<u8, Vec<(u64, UnitQuaternion<f32>)>>,
}

impl Alignments {
    /// The alignments of every sensor with orientation estimates in `rec`: configured, then
    /// as recorded.
    pub fn of(rec: &Recording, config: &SuitConfig) -> Alignments {
        let ids = rec.orientation.keys();
        let by_sensor = ids.map(|&id| (id, timeline(rec, config, id))).collect();
        Alignments { by_sensor }
    }

    /// The alignments of a simulation's truth in `rec`: its boards sit as configured (the
    /// recorded alignments are the estimates').
    pub fn of_truth(rec: &Recording, config: &SuitConfig) -> Alignments {
        let configured = Recording::default();
        let ids = rec.truth.keys();
        let by_sensor = ids
            .map(|&id| (id, timeline(&configured, config, id)))
            .collect();
        Alignments { by_sensor }
    }

    /// Sensor `id`'s `board_to_segment` in force at `t_ns` (identity for a sensor it does not
    /// know).
    pub fn board_to_segment(&self, id: u8, t_ns: u64) -> UnitQuaternion<f32> {
        let Some(line) = self.by_sensor.get(&id) else {
            return UnitQuaternion::identity();
        };
        let k = line.partition_point(|u| u.0 <= t_ns).max(1);
        line[k - 1].1
    }

    /// Sensor `id`'s segment orientation for its board orientation `board` at `t_ns`.
    pub fn segment(&self, id: u8, t_ns: u64, board: &UnitQuaternion<f32>) -> UnitQuaternion<f32> {
        segment_orientation(board, &self.board_to_segment(id, t_ns))
    }
}

fn timeline(rec: &Recording, config: &SuitConfig, id: u8) -> Vec<(u64, UnitQuaternion<f32>)> {
    let configured = protocol::SensorId::new(id)
        .and_then(|sid| config.placement(sid))
        .map(|p| p.board_to_segment)
        .unwrap_or_else(UnitQuaternion::identity);
    let mut out = vec![(0, configured)];
    for (k, c) in rec.calibration.iter().enumerate() {
        let start = k == 0 && c.source == START_SOURCE;
        if start && config.body_aligned() {
            continue;
        }
        if let Some(q) = c.sensors.get(&id) {
            // The start's alignment was in force from the first estimate on.
            out.push((if start { 0 } else { c.t_ns }, *q));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use tier2_recording::reader::{AlignmentChange, OrientationTrack};

    fn change(t_ns: u64, source: &str, q: UnitQuaternion<f32>) -> AlignmentChange {
        AlignmentChange {
            t_ns,
            source: source.into(),
            stage: String::new(),
            sensors: [(3u8, q)].into_iter().collect(),
        }
    }

    /// The start's alignment holds from 0, a re-take from its time on; the truth keeps the
    /// configured mounting; a sensor nobody recorded is taken as it is.
    #[test]
    fn a_recorded_re_take_holds_from_its_time_on() {
        let start = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
        let retake = UnitQuaternion::from_euler_angles(0.0, 0.2, 0.0);
        let mut rec = Recording::default();
        rec.orientation.insert(3, OrientationTrack::default());
        rec.truth.insert(3, OrientationTrack::default());
        rec.calibration = vec![
            change(500, START_SOURCE, start),
            change(2_000, "live view", retake),
        ];
        let config = SuitConfig::default();
        let a = Alignments::of(&rec, &config);
        assert_eq!(a.board_to_segment(3, 0), start);
        assert_eq!(a.board_to_segment(3, 1_999), start);
        assert_eq!(a.board_to_segment(3, 2_000), retake);
        let board = UnitQuaternion::from_euler_angles(0.3, -0.1, 0.5);
        assert!(
            a.segment(3, 3_000, &board)
                .angle_to(&(board * retake.inverse()))
                < 1e-6
        );
        let truth = Alignments::of_truth(&rec, &config);
        assert_eq!(truth.board_to_segment(3, 3_000), UnitQuaternion::identity());
        assert_eq!(a.board_to_segment(9, 3_000), UnitQuaternion::identity());
    }
}
