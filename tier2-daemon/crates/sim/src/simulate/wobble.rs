//! Soft-tissue wobble (`--mounting random-wobbling`): each board rings on its segment after
//! every heel strike, as skin-mounted sensors do on real people (docs/body.md, "Simulation
//! against reality": the real thigh boards carry 2.8× the simulated 10–30 Hz rate).
//!
//! Each heel strike at `t_k` turns board `i` about a seeded axis (segment axes) by
//! `A_i · e^{−s/τ} sin(2π f s)`, `s = t − t_k ≥ 0`, summed over the strikes: a damped
//! oscillation of the soft tissue excited by the impact (Wakeling & Nigg, J. Appl. Physiol. 90,
//! 2001: soft-tissue vibrations after heel strike at 10–50 Hz, damped within ≈ 0.1 s). The
//! carrier is `R_s·W(t)` with `W` about a fixed segment axis, so its rates are exact:
//! `ω_c = ω_s + R_s a θ̇`, `α_c = α_s + ω_s × (R_s a θ̇) + R_s a θ̈` (world axes).

use fusion::body::Segment;
use sim_bus::math::{Mat3, Vec3};
use sim_bus::rng::{self, Rng};
use sim_bus::truth::BodyState;
use sim_bus::walk::Walk;

/// Ringing frequency, Hz (Wakeling & Nigg 2001: 10–50 Hz; the real thigh boards' excess rate
/// is in 10–30 Hz).
pub const FREQ_HZ: f64 = 15.0;
/// Decay time, s (damping ratio 1/(2π f τ) ≈ 0.27).
pub const TAU_S: f64 = 0.04;

/// Peak turn per strike, degrees, by segment: chosen so that the added 10–30 Hz rate RMS is
/// what the real boards carry beyond the simulated walk (thigh ≈ 0.39 rad/s, shank ≈ 0.28,
/// arms and trunk ≈ 0.07; RMS ≈ 12.6 A rad/s for A in rad at ≈ 1.8 strikes per second) —
/// matched to the Kiel recordings' spectra, not to their joint-angle errors.
pub fn amplitude_deg(segment: Segment) -> f64 {
    match segment {
        Segment::LeftThigh | Segment::RightThigh => 1.8,
        Segment::LeftShin | Segment::RightShin => 1.3,
        _ => 0.3,
    }
}

/// Heel strikes of a walk: the instants a foot enters stance (1 ms steps).
pub fn heel_strikes(walk: &Walk, duration: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for side in [1.0, -1.0] {
        let mut was = walk.in_stance(0.0, side);
        let mut t = 0.0;
        while t < duration {
            t += 0.001;
            let now = walk.in_stance(t, side);
            if now && !was {
                out.push(t);
            }
            was = now;
        }
    }
    out.sort_by(f64::total_cmp);
    out
}

/// The wobble of every board: the strikes and each board's axis and amplitude.
#[derive(Debug, Clone)]
pub struct Wobble {
    /// Heel strikes, s, ascending.
    pub strikes: Vec<f64>,
    /// Seed of the axes.
    pub seed: u64,
}

impl Wobble {
    /// Board `body`'s axis (segment axes, unit) and amplitude, rad.
    pub fn axis(&self, body: usize) -> (Vec3, f64) {
        let mut r = Rng::new(rng::derive(self.seed, 0x30bb_0000 + body as u64));
        let z = 2.0 * r.uniform() - 1.0;
        let lon = core::f64::consts::TAU * r.uniform();
        let rho = (1.0 - z * z).max(0.0).sqrt();
        let seg = Segment::ALL[body.min(Segment::ALL.len() - 1)];
        (
            Vec3::new(rho * lon.cos(), rho * lon.sin(), z),
            amplitude_deg(seg).to_radians(),
        )
    }

    /// (θ, θ̇, θ̈) per unit amplitude at `t`.
    pub fn angle(&self, t: f64) -> (f64, f64, f64) {
        let w = core::f64::consts::TAU * FREQ_HZ;
        let first = self.strikes.partition_point(|&k| k < t - 12.0 * TAU_S);
        let mut sum = (0.0, 0.0, 0.0);
        for &k in &self.strikes[first..] {
            let s = t - k;
            if s < 0.0 {
                break;
            }
            let (e, sn, cs) = ((-s / TAU_S).exp(), (w * s).sin(), (w * s).cos());
            sum.0 += e * sn;
            sum.1 += e * (w * cs - sn / TAU_S);
            sum.2 += e * ((1.0 / (TAU_S * TAU_S) - w * w) * sn - 2.0 * w / TAU_S * cs);
        }
        sum
    }

    /// Board `body`'s carrier: segment state `s` turned by the wobble.
    pub fn apply(&self, body: usize, t: f64, s: BodyState) -> BodyState {
        let (axis, amp) = self.axis(body);
        let (th, thd, thdd) = self.angle(t);
        let a_world = s.rotation.mul_vec(axis);
        let w_wob = a_world * (amp * thd);
        BodyState {
            rotation: s.rotation.mul_mat(&Mat3::axis_angle(axis, amp * th)),
            omega: s.omega + w_wob,
            alpha: s.alpha + s.omega.cross(w_wob) + a_world * (amp * thdd),
            ..s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rates are the derivatives of the angle (central differences), the ringing dies
    /// out between strikes, and a walk has a heel strike per foot per stride.
    #[test]
    fn rates_are_exact_and_strikes_are_found() {
        let wob = Wobble {
            strikes: vec![1.0, 1.55, 2.1],
            seed: 3,
        };
        let h = 1e-6;
        for i in 0..400 {
            let t = 0.9 + i as f64 * 0.003 + 1.3e-4;
            let (a0, d0, dd0) = wob.angle(t);
            let (am, dm, _) = wob.angle(t - h);
            let (ap, dp, _) = wob.angle(t + h);
            assert!(((ap - am) / (2.0 * h) - d0).abs() < 1e-4, "t {t}");
            assert!(((dp - dm) / (2.0 * h) - dd0).abs() < 1e-1 * (1.0 + dd0.abs() * 1e-3));
            assert!(a0.abs() <= 1.0);
        }
        assert!(wob.angle(0.99).0 == 0.0 && wob.angle(1.54).0.abs() < 1e-4);
        let walk = Walk::default();
        let strikes = heel_strikes(&walk, 20.0);
        let per_s = strikes.len() as f64 / (walk.walk_end_s().min(20.0) - 3.0);
        assert!(
            (1.2..2.5).contains(&per_s),
            "{} strikes, {per_s}/s",
            strikes.len()
        );
    }
}
