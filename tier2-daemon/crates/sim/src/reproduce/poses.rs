//! A board held still in a sequence of poses (Table 5.4's calibration and test poses).

use sim_bus::math::{Mat3, Vec3};
use sim_bus::truth::{BodyState, Motion, Mount};

/// One board, still in each of `poses` for `hold_s` in turn; the first pose is also held for
/// `lead_s` before (the boards' boot).
#[derive(Debug, Clone, PartialEq)]
pub struct StillPoses {
    poses: Vec<Mat3>,
    hold_s: f64,
    lead_s: f64,
}

impl StillPoses {
    /// The poses (board → ENU rotations), each held `hold_s`, after `lead_s` in the first.
    pub fn new(poses: Vec<Mat3>, hold_s: f64, lead_s: f64) -> StillPoses {
        StillPoses {
            poses,
            hold_s,
            lead_s,
        }
    }

    /// How many poses.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Start and end of pose `i`'s hold, s.
    pub fn hold(&self, i: usize) -> (f64, f64) {
        let t0 = self.lead_s + i as f64 * self.hold_s;
        (t0, t0 + self.hold_s)
    }
}

impl Motion for StillPoses {
    fn body_count(&self) -> usize {
        1
    }
    fn body(&self, _body: usize, t: f64) -> BodyState {
        let i = (((t - self.lead_s) / self.hold_s).max(0.0) as usize).min(self.poses.len() - 1);
        BodyState::at_rest(self.poses[i], Vec3::new(0.0, 0.0, 1.0))
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount::default()
    }
    fn duration(&self) -> f64 {
        self.lead_s + self.poses.len() as f64 * self.hold_s
    }
}
