//! The pelvis the legs place (`fusion::body::root`) against the true pelvis, in the motions
//! whose feet stand on the floor (the walk's stance phases, the exercises' planted feet): for
//! `--body`'s functional figure and for each `--heading` mode's figure.

use fusion::body::root::RootTracker;
use fusion::body::PerSegment;
use fusion::body::{BodyDimensions, Segment};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;
use sim_bus::walk::Walk;
use sim_bus::wearer::Wearer;

use super::MotionChoice;

/// Where the body went.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RootScore {
    /// Distance the true pelvis travelled over the floor, m.
    pub distance_m: f64,
    /// Horizontal distance between estimated and true pelvis at the end, m.
    pub final_error_m: f64,
    /// Largest horizontal error, m.
    pub max_error_m: f64,
    /// Final error per distance walked, %.
    pub drift_percent: f64,
    /// RMS height above the floor of the estimated ankles of feet truly in stance, minus the
    /// ankle height (sinking negative), m.
    pub stance_floor_rms_m: f64,
    /// Largest |that|, m.
    pub stance_floor_max_m: f64,
    /// RMS pelvis height error, m.
    pub pelvis_height_rms_m: f64,
    /// Stance changes the tracker made.
    pub steps: u32,
}

/// Where the feet are in a motion with feet on the floor.
enum Feet {
    /// The walk's stance phases.
    Walk(Walk),
    /// Both feet planted throughout (ankle height, m).
    Planted(f64),
}

impl Feet {
    fn in_stance(&self, t: f64, side: f64) -> bool {
        match self {
            Feet::Walk(w) => w.in_stance(t, side),
            Feet::Planted(_) => true,
        }
    }
    fn ankle_height(&self) -> f64 {
        match self {
            Feet::Walk(w) => w.ankle_height,
            Feet::Planted(h) => *h,
        }
    }
}

/// Places the pelvis tick by tick and accumulates its errors.
pub struct RootScorer {
    feet: Feet,
    tracker: RootTracker,
    /// Each shin's previous (time, orientation), for its rate.
    prev_shin: [Option<(f64, UnitQuaternion<f32>)>; 2],
    max_error: f64,
    final_error: f64,
    height_sq: f64,
    ticks: u64,
    floor_sq: f64,
    floor_max: f64,
    floor_n: u64,
    steps: u32,
    distance: f64,
    last_true: Option<Vector3<f64>>,
}

impl RootScorer {
    /// A scorer for `choice` on `wearer` (proportions from stature); `None` for the motions
    /// whose truth slides its feet.
    pub fn new(choice: MotionChoice, wearer: &Wearer) -> Option<RootScorer> {
        let feet = match choice {
            MotionChoice::Walk => Feet::Walk(Walk::for_wearer(wearer)),
            MotionChoice::Exercises => Feet::Planted(wearer.ankle_height()),
            _ => return None,
        };
        let dims = BodyDimensions::from_height(wearer.height_m as f32);
        Some(RootScorer {
            feet,
            tracker: RootTracker::new(dims, BodyDimensions::ankle_height(wearer.height_m as f32)),
            prev_shin: [None; 2],
            max_error: 0.0,
            final_error: 0.0,
            height_sq: 0.0,
            ticks: 0,
            floor_sq: 0.0,
            floor_max: 0.0,
            floor_n: 0,
            steps: 0,
            distance: 0.0,
            last_true: None,
        })
    }

    /// One tick at motion time `t`: the figure's `segments`, the two shins' latest (time,
    /// orientation) of board or segment (for their rates: the mounting does not change an
    /// angle), and the true pelvis.
    pub fn add(
        &mut self,
        t: f64,
        segments: &PerSegment<UnitQuaternion<f32>>,
        shins: [(f64, UnitQuaternion<f32>); 2],
        true_pelvis: Vector3<f64>,
    ) {
        let mut rates = [0.0f32; 2];
        for (k, now) in shins.into_iter().enumerate() {
            rates[k] = self.prev_shin[k]
                .filter(|p| now.0 > p.0)
                .map(|p| (p.1.inverse() * now.1).angle() / (now.0 - p.0) as f32)
                .unwrap_or(0.0);
            self.prev_shin[k] = Some(now);
        }
        let e = self.tracker.update(segments, rates);
        if let Some(l) = self.last_true {
            self.distance += (true_pelvis.xy() - l.xy()).norm();
        }
        self.last_true = Some(true_pelvis);
        let err = (e.pelvis.xy().cast::<f64>() - true_pelvis.xy()).norm();
        self.max_error = self.max_error.max(err);
        self.final_error = err;
        self.height_sq += (f64::from(e.pelvis.z) - true_pelvis.z).powi(2);
        self.ticks += 1;
        for (k, side) in [(0usize, 1.0), (1, -1.0)] {
            if self.feet.in_stance(t, side) {
                let h = f64::from(e.ankles[k].z) - self.feet.ankle_height();
                self.floor_sq += h * h;
                self.floor_max = self.floor_max.max(h.abs());
                self.floor_n += 1;
            }
        }
        self.steps = e.steps;
    }

    /// The errors so far.
    pub fn score(&self) -> RootScore {
        RootScore {
            distance_m: self.distance,
            final_error_m: self.final_error,
            max_error_m: self.max_error,
            drift_percent: 100.0 * self.final_error / self.distance.max(1e-9),
            stance_floor_rms_m: (self.floor_sq / self.floor_n.max(1) as f64).sqrt(),
            stance_floor_max_m: self.floor_max,
            pelvis_height_rms_m: (self.height_sq / self.ticks.max(1) as f64).sqrt(),
            steps: self.steps,
        }
    }
}

/// The two shins, left then right.
pub const SHINS: [Segment; 2] = [Segment::LeftShin, Segment::RightShin];
