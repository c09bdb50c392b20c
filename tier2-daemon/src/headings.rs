//! The figure's headings in the pipeline (`[body] heading`, issue 17): with `"joints"` or
//! `"no-compass"` the body is drawn from a [`HeadingKeeper`] on each garment tick (the nine
//! boards' latest estimates) instead of from each board's own compass. The boards' own
//! orientations (`/sensor/N/orientation`) stay as their filters give them; only the body
//! (`/body/…`, VMC, Zenoh) takes the kept headings.

use fusion::body::heading::{BoardReading, BoardSites, HeadingKeeper, HeadingMode, KEEPER_JOINTS};
use fusion::body::Segment;
use nalgebra::UnitQuaternion;

use crate::config::SuitConfig;
use crate::tracker::Estimate;

/// The wearer stands still this long after the first tick (the keeper's gyro offsets).
pub const STILL_START_S: f32 = 1.5;

/// A kept figure older than this (a board stopped reporting, its gyro faulty) is not used, ns:
/// the body falls back to the boards' own filters.
const STALE_NS: u64 = 250_000_000;

/// Gathers the nine boards' estimates into garment ticks.
#[derive(Debug, Clone, Default)]
pub struct TickAssembler {
    latest: [Option<(u64, BoardReading)>; 9],
    /// Boards with a sample since the last tick: a tick takes each board's sample once.
    fresh: [bool; 9],
}

impl TickAssembler {
    /// Take one estimate; once every segment's board has a sample since the last tick, return
    /// the tick: the nine sample times (ns) and readings by [`Segment::index`]. Estimates
    /// without a sample (faulty gyro chip) are not taken.
    pub fn push(&mut self, est: &Estimate) -> Option<([u64; 9], [BoardReading; 9])> {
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
        self.fresh = [false; 9];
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
    board_to_segment_inv: [UnitQuaternion<f32>; 9],
    /// The latest kept segment orientations and their tick time.
    kept: Option<(u64, [UnitQuaternion<f32>; 9])>,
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
        let mut b2s = [None; 9];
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
        let b2s: [UnitQuaternion<f32>; 9] = core::array::from_fn(|i| b2s[i]);
        let levers = BoardSites::GARMENT.lever_arms(&config.body, &b2s);
        // The keeper's configuration is a constant that validates.
        let keeper =
            HeadingKeeper::new(config.heading, KEEPER_JOINTS, STILL_START_S, Some(levers)).ok()?;
        Some(LiveHeadings {
            keeper,
            ticks: TickAssembler::default(),
            last_tick_ns: None,
            board_to_segment_inv: b2s.map(|q| q.inverse()),
            kept: None,
            refused_ticks: 0,
        })
    }

    /// Take one estimate (every estimate the pipeline makes, in order).
    pub fn on_estimate(&mut self, est: &Estimate) {
        // Follow re-taken N-poses: the tracker's mounting is the one in force.
        self.board_to_segment_inv[est.segment.index()] =
            est.board.inverse() * est.segment_orientation;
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

    /// The segment orientations to draw the body with at `t_ns`, if a recent tick was kept.
    pub fn segments(&self, t_ns: u64) -> Option<[Option<UnitQuaternion<f32>>; 9]> {
        let (t, seg) = self.kept?;
        (t_ns.saturating_sub(t) <= STALE_NS).then(|| seg.map(Some))
    }
}
