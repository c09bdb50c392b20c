//! Online hard-iron estimation: the field offset `h` fixed to the board (a residual of the
//! magnetometer calibration, or a magnet that travels with the sensor), fitted while the board
//! turns and removed before the disturbance gates and the heading correction see the field.
//!
//! Why: a board-fixed offset makes the measured field `R⊤m_E + h` change norm and dip with the
//! orientation, so the disturbance gates reject it at some orientations and pass it at others —
//! and the samples they pass are the damaging ones (an offset perpendicular to the earth field
//! changes the norm least and the direction most: 5 µT across 44 µT is +0.6 % of norm and 6.5°
//! of direction). Removing `h` makes the gates see the homogeneous field they are built for.
//!
//! The fit is the sphere `|m − h|² = B²`, linear in `(h, B² − |h|²)` (least squares over
//! the field's moments in a sliding window): `h = ½ C⁻¹ cov(m, |m|²)` with `C` the
//! field's covariance. It is used only when the board has turned enough for `h` to be
//! observable (`C` spread in all three axes) and the sphere fits (a field that changes with
//! position, like a magnet lying nearby, does not), so a poor fit never moves `h`. Moments in
//! f64: they are sums of |m|⁴ over thousands of samples, decimated to 50 Hz, so the cost is
//! negligible.

// Index loops over the 3-vectors read like the maths they implement.
#![allow(clippy::needless_range_loop)]

use super::vecmath::Vec3;

/// Samples enter the fit at most this often, s.
const FEED_PERIOD: f32 = 0.02;

/// Sums of the field's moments over a stretch of time: Σ1, Σm, Σm mᵀ (xx, yy, zz, xy, xz, yz),
/// Σm|m|², Σ|m|², Σ|m|⁴. Additive, so a window is the sum of its blocks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Moments {
    w: f64,
    m1: [f64; 3],
    m2: [f64; 6],
    q: [f64; 3],
    q0: f64,
    q2: f64,
}

impl Moments {
    fn add(&mut self, o: &Moments) {
        self.w += o.w;
        for j in 0..3 {
            self.m1[j] += o.m1[j];
            self.q[j] += o.q[j];
        }
        for k in 0..6 {
            self.m2[k] += o.m2[k];
        }
        self.q0 += o.q0;
        self.q2 += o.q2;
    }
}

/// Blocks in the fit's window: the window slides by a quarter of its length, and data older than
/// the window is gone entirely (a magnet taken off leaves no trace after one window, which an
/// exponential forgetting would keep for several time constants).
const BLOCKS: usize = 4;

/// The moments of the last [`BLOCKS`] complete blocks and of the current one, and the offset
/// in use.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct HardIron {
    blocks: [Moments; BLOCKS],
    next_block: usize,
    current: Moments,
    block_time: f32,
    /// Sum and count of the raw samples since the last feed (each feed is their mean, which
    /// takes the sample noise, ≈ 2 % of the norm per sample on BROAD, out of the residual).
    pending: [f32; 3],
    pending_n: u32,
    since_feed: f32,
    /// The offset removed from every field sample, µT (board axes).
    pub(super) offset: Vec3,
    /// A fit has been accepted.
    pub(super) valid: bool,
}

/// Limits of an acceptable fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FitLimits {
    /// Length of the fit's window, s.
    pub(super) time: f32,
    /// Largest RMS residual of |m − h| relative to B.
    pub(super) max_residual: f32,
    /// Smallest spread of the field in its least-spread direction, relative to B.
    pub(super) min_spread: f32,
}

impl HardIron {
    /// Add the raw field sample `m` (µT) taken `dt` after the previous one; refit at the end of
    /// each block.
    pub(super) fn feed(&mut self, m: Vec3, dt: f32, limits: &FitLimits) {
        self.since_feed += dt;
        for j in 0..3 {
            self.pending[j] += m[j];
        }
        self.pending_n += 1;
        if self.since_feed < FEED_PERIOD {
            return;
        }
        let k = 1.0 / self.pending_n as f32;
        let m = [
            (self.pending[0] * k) as f64,
            (self.pending[1] * k) as f64,
            (self.pending[2] * k) as f64,
        ];
        self.block_time += self.since_feed;
        self.pending = [0.0; 3];
        self.pending_n = 0;
        self.since_feed = 0.0;
        let n2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
        let c = &mut self.current;
        c.w += 1.0;
        for j in 0..3 {
            c.m1[j] += m[j];
            c.q[j] += m[j] * n2;
        }
        let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
        for (k, (a, b)) in pairs.iter().enumerate() {
            c.m2[k] += m[*a] * m[*b];
        }
        c.q0 += n2;
        c.q2 += n2 * n2;
        if self.block_time >= limits.time / BLOCKS as f32 {
            self.blocks[self.next_block] = self.current;
            self.next_block = (self.next_block + 1) % BLOCKS;
            self.current = Moments::default();
            self.block_time = 0.0;
            self.solve(limits);
        }
    }

    fn solve(&mut self, limits: &FitLimits) {
        let mut s = Moments::default();
        for b in &self.blocks {
            s.add(b);
        }
        // A full window (the blocks fill one by one from the start).
        if s.w < 0.9 * (limits.time / FEED_PERIOD) as f64 {
            return;
        }
        let w = s.w;
        let mean = [s.m1[0] / w, s.m1[1] / w, s.m1[2] / w];
        let c = |k: usize, a: usize, b: usize| s.m2[k] / w - mean[a] * mean[b];
        let cm = [
            [c(0, 0, 0), c(3, 0, 1), c(4, 0, 2)],
            [c(3, 0, 1), c(1, 1, 1), c(5, 1, 2)],
            [c(4, 0, 2), c(5, 1, 2), c(2, 2, 2)],
        ];
        let ybar = s.q0 / w;
        let cy = [
            s.q[0] / w - mean[0] * ybar,
            s.q[1] / w - mean[1] * ybar,
            s.q[2] / w - mean[2] * ybar,
        ];
        let Some(ci) = inv3(&cm) else { return };
        let h = [
            0.5 * (ci[0][0] * cy[0] + ci[0][1] * cy[1] + ci[0][2] * cy[2]),
            0.5 * (ci[1][0] * cy[0] + ci[1][1] * cy[1] + ci[1][2] * cy[2]),
            0.5 * (ci[2][0] * cy[0] + ci[2][1] * cy[1] + ci[2][2] * cy[2]),
        ];
        let hh = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
        let b2 = ybar - 2.0 * (mean[0] * h[0] + mean[1] * h[1] + mean[2] * h[2]) + hh;
        if !b2.is_finite() || b2 <= 0.0 {
            return;
        }
        // Residual of the least-squares fit: var(|m|²) − var(2 m·h), with |m|² ≈ B² + 2B·δ for a
        // norm error δ, so the RMS norm error is √var / (2B).
        let var_y = s.q2 / w - ybar * ybar;
        let chc = (0..3)
            .map(|a| h[a] * (0..3).map(|b| cm[a][b] * h[b]).sum::<f64>())
            .sum::<f64>();
        let var_r = (var_y - 4.0 * chc).max(0.0);
        let rel_residual = libm::sqrt(var_r) / (2.0 * b2);
        // 1/trace(C⁻¹) ≤ the smallest eigenvalue of C: a conservative spread test.
        let spread2 = 1.0 / (ci[0][0] + ci[1][1] + ci[2][2]);
        let ok_spread = spread2 > 0.0
            && spread2 >= (limits.min_spread as f64) * (limits.min_spread as f64) * b2;
        if ok_spread && rel_residual <= limits.max_residual as f64 && hh < 4.0 * b2 {
            self.offset = [h[0] as f32, h[1] as f32, h[2] as f32];
            self.valid = true;
        }
    }

    /// `m` with the offset removed.
    pub(super) fn correct(&self, m: Vec3) -> Vec3 {
        [
            m[0] - self.offset[0],
            m[1] - self.offset[1],
            m[2] - self.offset[2],
        ]
    }
}

fn inv3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |a: usize, b: usize, d: usize, e: usize| m[a][b] * m[d][e] - m[a][e] * m[d][b];
    let cof = [
        [c(1, 1, 2, 2), -c(1, 0, 2, 2), c(1, 0, 2, 1)],
        [-c(0, 1, 2, 2), c(0, 0, 2, 2), -c(0, 0, 2, 1)],
        [c(0, 1, 1, 2), -c(0, 0, 1, 2), c(0, 0, 1, 1)],
    ];
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    if !(det.is_finite() && det.abs() > 1e-12) {
        return None;
    }
    // The inverse is the transposed cofactor matrix over the determinant.
    let mut inv = [[0.0; 3]; 3];
    for (a, row) in inv.iter_mut().enumerate() {
        for (b, v) in row.iter_mut().enumerate() {
            *v = cof[b][a] / det;
        }
    }
    Some(inv)
}
