//! The HMC6343 hard-iron user calibration's "two steady rotations" (thesis sec. 3.4.3, after
//! the datasheet's "User Hard-Iron Calibration"): every board of the garment on a jig, turned
//! 360° about its fore-aft axis and then 360° about the vertical, so that the compass's min/max
//! of each magnetometer axis brackets that axis's full swing and the midpoints are the
//! hard-iron offsets.
//!
//! Script (defaults): level and still for [`HardIronTurns::hold_s`] (2 s); the **roll turn**, a
//! steady 360° roll about the board's own x axis, kept horizontal (the datasheet's
//! "360 degrees about X (Fore-Aft)"; it sweeps y and z through ±√(B² − B_x²), at least the
//! 45.3 µT vertical field); hold 2 s; the **level turn**, a steady 360° turn about the vertical
//! with the board level, z up (heading increasing; it sweeps x and y through ±B_h, 21.1 µT);
//! hold 2 s, level, "until the exit calibration command is issued" (datasheet). 34 s in all.
//! Each turn runs at [`HardIronTurns::rate_deg_s`] (30 °/s) with minimum-jerk start and stop
//! ramps of [`HardIronTurns::ramp_s`] (2 s), so it is 14 s long and 10 s of it steady.
//!
//! Why not a second turn about the vertical with the board upright: whatever axis is vertical
//! during a turn reads a constant ±B_v = ±45.3 µT, outside the ±21.1 µT the horizontal axes
//! sweep, so the part's min/max midpoint of that axis lands ≈ (B_v − B_h)/2 ≈ 12 µT off
//! (`tests/hard_iron.rs` shows it). A roll about a horizontal axis swings the axes it sweeps
//! symmetrically, through the vertical field both ways.
//!
//! Pitch stays 0 throughout, so the firmware's compass frame switch (|pitch| > 60°) never fires
//! and the part stays in the level frame; roll passes through ±90° and 180° (upside down),
//! where the level-frame words stay well conditioned. Each of the nine bodies starts at its own
//! heading (40° further per body) and place on the jig, 0.3 m apart; a board turns about its own
//! origin, so it feels no linear acceleration.
//!
//! ```
//! use sim_bus::hard_iron_turns::HardIronTurns;
//! use sim_bus::truth::Motion;
//!
//! let m = HardIronTurns::default();
//! // Enter calibration (0x71) before `start`, exit (0x7E) after `end`.
//! let (start, end) = m.turns_window();
//! assert_eq!((start, end), (2.0, 32.0));
//! assert_eq!(m.duration(), 34.0);
//! let mid = 0.5 * (m.roll_turn().0 + m.roll_turn().1);
//! assert!((m.body(3, mid).omega.norm().to_degrees() - 30.0).abs() < 1e-9); // steady 30 °/s
//! assert_eq!(m.body(3, end + 1.0).omega.norm(), 0.0);
//! ```

use crate::math::{Mat3, Vec3};
use crate::truth::{Ang, BodyState, Motion, Mount};

const DEG: f64 = core::f64::consts::PI / 180.0;

/// The two-turn hard-iron calibration script (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardIronTurns {
    /// Still hold before, between and after the turns, s (default 2).
    pub hold_s: f64,
    /// Steady rate of each turn, °/s (default 30; the peak rate, reached after the ramp).
    pub rate_deg_s: f64,
    /// Minimum-jerk ramp from rest to the steady rate and back, s (default 2).
    pub ramp_s: f64,
    /// Extra start heading per body, rad (default 40°).
    pub heading_step: f64,
    /// Bodies (boards on the jig), 1..=9 (default 9).
    pub bodies: usize,
}

impl Default for HardIronTurns {
    fn default() -> Self {
        HardIronTurns {
            hold_s: 2.0,
            rate_deg_s: 30.0,
            ramp_s: 2.0,
            heading_step: 40.0 * DEG,
            bodies: 9,
        }
    }
}

impl HardIronTurns {
    fn rate(&self) -> f64 {
        self.rate_deg_s.max(1.0) * DEG
    }
    fn ramp(&self) -> f64 {
        self.ramp_s.max(0.0)
    }
    /// Length of one turn, s: 360° at the steady rate plus one ramp (the two half-speed ramps).
    pub fn turn_s(&self) -> f64 {
        core::f64::consts::TAU / self.rate() + self.ramp()
    }
    /// The first turn (360° roll about the board's horizontal x axis), s: `(start, end)`.
    pub fn roll_turn(&self) -> (f64, f64) {
        let t0 = self.hold_s;
        (t0, t0 + self.turn_s())
    }
    /// The second turn (360° about the vertical, board level), s: `(start, end)`.
    pub fn level_turn(&self) -> (f64, f64) {
        let t0 = self.roll_turn().1 + self.hold_s;
        (t0, t0 + self.turn_s())
    }
    /// From the start of the first turn to the end of the second, s: the user calibration
    /// must be entered (0x71) before the start and exited (0x7E) after the end, both inside the
    /// still holds.
    pub fn turns_window(&self) -> (f64, f64) {
        (self.roll_turn().0, self.level_turn().1)
    }
    /// Body `body`'s heading before and after the turns, rad (clockwise from north).
    pub fn start_heading(&self, body: usize) -> f64 {
        body.min(self.body_count() - 1) as f64 * self.heading_step
    }

    /// One steady 360° turn over `(t0, t1)`: ramp up, constant rate, ramp down.
    fn turn(&self, t: f64, (t0, t1): (f64, f64)) -> Ang {
        let (w, r) = (self.rate(), self.ramp());
        // The ramps cover rate·ramp/2 each, so the angle is rate·(t1 − t0 − ramp) = 360°.
        Ang::ramp_integral(t, t0, t0 + r, w).plus(Ang::ramp_integral(t, t1 - r, t1, -w))
    }
}

impl Motion for HardIronTurns {
    fn body_count(&self) -> usize {
        self.bodies.clamp(1, 9)
    }
    fn body(&self, body: usize, t: f64) -> BodyState {
        let t = t.clamp(0.0, self.duration());
        let b = body.min(self.body_count() - 1);
        let heading = Ang::constant(self.start_heading(b))
            .plus(self.turn(t, self.level_turn()))
            .scale(-1.0)
            .plus(Ang::constant(core::f64::consts::FRAC_PI_2));
        // R = Rz(π/2 − h) · Rx(roll) (docs/frames.md, pitch 0): the roll is about the board's
        // own x, horizontal at every heading.
        BodyState::at_rest(Mat3::IDENTITY, Vec3::new(0.3 * b as f64, 0.0, 0.8))
            .then_axis(Vec3::Z, heading)
            .then_axis(Vec3::X, self.turn(t, self.roll_turn()))
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount::default()
    }
    fn duration(&self) -> f64 {
        self.level_turn().1 + self.hold_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_are_steady_full_turns_between_still_level_holds() {
        let m = HardIronTurns::default();
        let (r0, r1) = m.roll_turn();
        let (l0, l1) = m.level_turn();
        assert_eq!((r0, r1, l0, l1), (2.0, 16.0, 18.0, 32.0));
        for b in [0, 4, 8] {
            let h = m.start_heading(b);
            for t in [0.5, 0.5 * (r1 + l0), m.duration() - 0.5] {
                let s = m.body(b, t);
                assert_eq!(s.omega.norm(), 0.0, "body {b} at {t}");
                let hpr = s.rotation.to_hpr();
                let dh = (hpr.heading - h).rem_euclid(core::f64::consts::TAU);
                assert!(
                    dh.min(core::f64::consts::TAU - dh) < 1e-9,
                    "body {b} at {t}"
                );
                assert!(hpr.pitch.abs() < 1e-9 && hpr.roll.abs() < 1e-9);
            }
            // Steady at 30 °/s: about the board's x in the roll turn, the vertical in the other.
            let w = m.body(b, r0 + 5.0).omega_body();
            assert!((w.x - 30.0 * DEG).abs() < 1e-12 && w.y.abs() + w.z.abs() < 1e-12);
            let w = m.body(b, l0 + 5.0).omega;
            assert!((w.z + 30.0 * DEG).abs() < 1e-12 && w.x.abs() + w.y.abs() < 1e-12);
        }
    }
}
