//! The figure's headings in the pipeline (`[body] heading`, issue 17): with `"joints"` or
//! `"no-compass"` the body is drawn from a [`HeadingKeeper`] on each garment tick (the nine
//! boards' latest estimates) instead of from each board's own compass. The boards' own
//! orientations (`/sensor/N/orientation`) stay as their filters give them; only the body
//! (`/body/…`, VMC, Zenoh) takes the kept headings.

use fusion::body::heading::{BoardReading, BoardSites, HeadingKeeper, HeadingMode, KEEPER_JOINTS};
use fusion::body::{BodyDimensions, Segment};
use fusion::body::{PerSegment, SEGMENT_COUNT};
use fusion::joint::LeverArms;
use nalgebra::UnitQuaternion;

use crate::config::SuitConfig;
use crate::tracker::Estimate;

/// The wearer stands still this long after the first tick (the keeper's gyro offsets).
pub const STILL_START_S: f32 = 1.5;

/// A kept figure older than this (a board stopped reporting, its gyro faulty) is not used, ns:
/// the body falls back to the boards' own filters.
const STALE_NS: u64 = 250_000_000;

/// A board's mounting that moves by more than this has been re-taken (an N-pose), rad: far
/// above the f32 rounding of recovering it from each estimate, far below any re-take's change.
const RETAKE_RAD: f32 = 1e-3;

/// Gathers the nine boards' estimates into garment ticks.
#[derive(Debug, Clone, Default)]
pub struct TickAssembler {
    latest: PerSegment<Option<(u64, BoardReading)>>,
    /// Boards with a sample since the last tick: a tick takes each board's sample once.
    fresh: PerSegment<bool>,
}

impl TickAssembler {
    /// Take one estimate; once every segment's board has a sample since the last tick, return
    /// the tick: the nine sample times (ns) and readings by [`Segment::index`]. Estimates
    /// without a sample (faulty gyro chip) are not taken.
    pub fn push(&mut self, est: &Estimate) -> Option<(PerSegment<u64>, PerSegment<BoardReading>)> {
        let i = est.segment.index();
        let s = est.sample?;
        self.latest[i] = Some((
            est.t_ns,
            BoardReading {
                orientation: est.board,
                gyro: s.gyro,
                accel: s.accel,
            },
        ));
        self.fresh[i] = true;
        if !self.fresh.iter().all(|f| *f) {
            return None;
        }
        self.fresh = [false; SEGMENT_COUNT];
        let all: Vec<(u64, BoardReading)> = self.latest.iter().copied().collect::<Option<_>>()?;
        Some((
            core::array::from_fn(|k| all[k].0),
            core::array::from_fn(|k| all[k].1),
        ))
    }
}

/// The keeper in the pipeline.
#[derive(Debug, Clone)]
pub struct LiveHeadings {
    keeper: HeadingKeeper,
    ticks: TickAssembler,
    last_tick_ns: Option<u64>,
    /// Per segment: segment = board ⊗ this (the mounting undone, as the trackers do).
    board_to_segment_inv: PerSegment<UnitQuaternion<f32>>,
    /// The figure's proportions, for the lever arms after a re-take.
    body: BodyDimensions,
    /// The latest kept segment orientations and their tick time.
    kept: Option<(u64, PerSegment<UnitQuaternion<f32>>)>,
    /// Ticks the joint estimators refused (out-of-range samples), skipped.
    pub refused_ticks: u64,
}

impl LiveHeadings {
    /// The keeper for `config`'s `[body] heading`; `None` for `"compass"` (the boards' own
    /// filters are the body) or when not all nine segments carry a board (the joints need
    /// every parent; logged).
    pub fn new(config: &SuitConfig) -> Option<LiveHeadings> {
        if config.heading == HeadingMode::Compass {
            return None;
        }
        let mut b2s = [None; SEGMENT_COUNT];
        for p in &config.sensors {
            b2s[p.segment.index()] = Some(p.board_to_segment);
        }
        let Some(b2s) = b2s.iter().copied().collect::<Option<Vec<_>>>() else {
            tracing::warn!(
                "[body] heading = {:?} needs a board on each of the nine segments; \
                 the body uses each board's compass",
                config.heading
            );
            return None;
        };
        let b2s: PerSegment<UnitQuaternion<f32>> = core::array::from_fn(|i| b2s[i]);
        let levers = BoardSites::GARMENT.lever_arms(&config.body, &b2s);
        // The keeper's configuration is a constant that validates.
        let keeper =
            HeadingKeeper::new(config.heading, KEEPER_JOINTS, STILL_START_S, Some(levers)).ok()?;
        Some(LiveHeadings {
            keeper,
            ticks: TickAssembler::default(),
            last_tick_ns: None,
            board_to_segment_inv: b2s.map(|q| q.inverse()),
            body: config.body,
            kept: None,
            refused_ticks: 0,
        })
    }

    /// Take one estimate (every estimate the pipeline makes, in order).
    pub fn on_estimate(&mut self, est: &Estimate) {
        // Follow re-taken N-poses: the tracker's mounting is the one in force, and the joint
        // centres move with it in the boards' frames.
        let i = est.segment.index();
        let mounting = est.board.inverse() * est.segment_orientation;
        let moved = self.board_to_segment_inv[i].angle_to(&mounting) > RETAKE_RAD;
        self.board_to_segment_inv[i] = mounting;
        if moved {
            self.follow_retake();
        }
        let Some((times, boards)) = self.ticks.push(est) else {
            return;
        };
        let t = times[Segment::Torso.index()];
        let dt = self
            .last_tick_ns
            .map_or(0.0, |l| t.saturating_sub(l) as f32 * 1e-9);
        self.last_tick_ns = Some(t);
        if !(dt > 0.0 && dt < 0.5) {
            return;
        }
        match self.keeper.update(dt, &boards) {
            Ok(q) => {
                let seg = core::array::from_fn(|i| q[i] * self.board_to_segment_inv[i]);
                self.kept = Some((t, seg));
            }
            Err(e) => {
                self.refused_ticks += 1;
                tracing::debug!(error = %e, "heading keeper refused a tick");
            }
        }
    }

    /// The lever arms for the alignment now in force (the keeper's configuration validated
    /// the garment's at the start; a figure that gives none valid keeps the old ones, logged).
    fn follow_retake(&mut self) {
        let b2s = self.board_to_segment_inv.map(|q| q.inverse());
        let levers = BoardSites::GARMENT.lever_arms(&self.body, &b2s);
        if let Err(e) = self.keeper.set_lever_arms(&levers) {
            tracing::warn!(error = %e, "the re-taken alignment's lever arms were refused");
        }
    }

    /// The joint centre → board lever arms in use ([`fusion::body::heading::LINKS`] order).
    pub fn lever_arms(&self) -> [LeverArms; 8] {
        self.keeper.lever_arms()
    }

    /// The segment orientations to draw the body with at `t_ns`, if a recent tick was kept.
    pub fn segments(&self, t_ns: u64) -> Option<PerSegment<Option<UnitQuaternion<f32>>>> {
        let (t, seg) = self.kept?;
        (t_ns.saturating_sub(t) <= STALE_NS).then(|| seg.map(Some))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fusion::body::heading::HeadingMode;
    use nalgebra::Vector3;
    use protocol::SensorId;

    fn estimate(segment: Segment, mounting: UnitQuaternion<f32>) -> Estimate {
        let board = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.2, 0.3));
        Estimate {
            t_ns: 0,
            sensor: SensorId::new(segment.index() as u8).unwrap(),
            segment,
            board,
            segment_orientation: board * mounting,
            angles: Default::default(),
            limb: [1.0, 0.0, 0.0],
            sample: None,
        }
    }

    #[test]
    fn a_retaken_mounting_moves_the_joint_centres_in_the_board_frames() {
        let config = SuitConfig {
            heading: HeadingMode::Joints,
            ..SuitConfig::default()
        };
        let mut live = LiveHeadings::new(&config).unwrap();
        let mut b2s = [UnitQuaternion::identity(); SEGMENT_COUNT];
        for p in &config.sensors {
            b2s[p.segment.index()] = p.board_to_segment;
        }
        let garment = BoardSites::GARMENT.lever_arms(&config.body, &b2s);
        assert_eq!(live.lever_arms(), garment);
        // The same mounting again (as every estimate carries it): nothing moves.
        let thigh = Segment::LeftThigh;
        live.on_estimate(&estimate(thigh, b2s[thigh.index()].inverse()));
        assert_eq!(live.lever_arms(), garment);
        // A re-take turns the thigh board's mounting by 10°: its hip and knee lever arms follow.
        b2s[thigh.index()] = UnitQuaternion::from_scaled_axis(Vector3::z() * 10f32.to_radians())
            * b2s[thigh.index()];
        live.on_estimate(&estimate(thigh, b2s[thigh.index()].inverse()));
        let expected = BoardSites::GARMENT.lever_arms(&config.body, &b2s);
        assert_ne!(expected, garment);
        for (got, want) in live.lever_arms().iter().zip(&expected) {
            for (g, w) in got.a.iter().chain(&got.b).zip(want.a.iter().chain(&want.b)) {
                assert!((g - w).abs() < 1e-5, "{got:?} vs {want:?}");
            }
        }
    }
}
