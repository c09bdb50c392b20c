//! The error-state (multiplicative) Kalman filter behind the joint estimator: the relative
//! orientation `q` (b's frame → a's frame), the two gyro biases and, when asked for, the two
//! lever arms and the two accelerometers' board-fixed offsets: 9 to 21 error states, blocks of
//! three `[δθ (a frame), δb_a, δb_b, (δr_a, δr_b), (δo_a, δo_b)]` with `q_true = Exp(δθ) ⊗ q`
//! (Markley 2003; Solà 2017, sec. 7). Keeping only the *relative* orientation drops the two
//! absolute headings that MEKF-acc (Weygers & Kok 2020) carries but no measurement reaches, so
//! the filter has nothing unobservable to drift in.
//!
//! The covariance holds only the states estimated (given lever arms and calibrated
//! accelerometers have none), and its size is known at compile time: a 9-, 15- or 21-state
//! matrix, so every product is a fixed-size one. Fixed sizes, no allocation.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

use super::exp_map::exp;

/// The error-state blocks, three components each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// Relative orientation (a frame).
    Theta,
    /// Gyro bias of sensor a.
    BiasA,
    /// Gyro bias of sensor b.
    BiasB,
    /// Lever arm of sensor a (a frame).
    LeverA,
    /// Lever arm of sensor b (b frame).
    LeverB,
    /// Accelerometer offset of sensor a (a frame).
    AccelA,
    /// Accelerometer offset of sensor b (b frame).
    AccelB,
}

impl Block {
    /// Every block, in state order.
    pub const ALL: [Block; 7] = [
        Block::Theta,
        Block::BiasA,
        Block::BiasB,
        Block::LeverA,
        Block::LeverB,
        Block::AccelA,
        Block::AccelB,
    ];
}

/// A measurement's Jacobian `H`, `M` rows, by block: the blocks not set are zero, and the
/// blocks of states the filter does not estimate are ignored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jacobian<const M: usize> {
    blocks: [Option<SMatrix<f64, M, 3>>; 7],
}

impl<const M: usize> Default for Jacobian<M> {
    fn default() -> Jacobian<M> {
        Jacobian { blocks: [None; 7] }
    }
}

impl<const M: usize> Jacobian<M> {
    /// The block, if set.
    pub fn get(&self, block: Block) -> Option<&SMatrix<f64, M, 3>> {
        self.blocks[block as usize].as_ref()
    }

    /// Set the block.
    pub fn set(&mut self, block: Block, value: SMatrix<f64, M, 3>) {
        self.blocks[block as usize] = Some(value);
    }
}

/// A measurement `y = H δx + v`, `v ~ N(0, diag(var))`, of `M` components; `innovation` is
/// the measured minus the predicted value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<const M: usize> {
    /// `H`, by block.
    pub h: Jacobian<M>,
    /// Measured minus predicted.
    pub innovation: SVector<f64, M>,
    /// Each component's noise variance.
    pub var: SVector<f64, M>,
}

/// Which block of the covariance each state block is (`None`: not estimated).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    at: [Option<u8>; 7],
}

impl Layout {
    /// θ and the biases first (fixed places: the prediction's F touches only them), then the
    /// lever arms and the accelerometer offsets when they are estimated.
    fn new(levers: bool, offsets: bool) -> Layout {
        let mut at = [Some(0), Some(1), Some(2), None, None, None, None];
        let mut next = 3;
        for (estimated, pair) in [(levers, [3, 4]), (offsets, [5, 6])] {
            if estimated {
                for b in pair {
                    at[b] = Some(next);
                    next += 1;
                }
            }
        }
        Layout { at }
    }

    fn of(&self, block: Block) -> Option<usize> {
        self.at[block as usize].map(usize::from)
    }
}

/// The covariance of the estimated states, by size. Its size is the largest variant's (no
/// allocation in the filter, so no boxing): 3.5 KiB, as the one 21 × 21 matrix was before.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)]
enum Covariance {
    /// θ and the biases.
    Nine(Cov<3>),
    /// Those and either the lever arms or the accelerometer offsets.
    Fifteen(Cov<5>),
    /// Everything.
    TwentyOne(Cov<7>),
}

/// A symmetric covariance of `B` × `B` blocks of 3 × 3: every product is one of whole 3 × 3
/// (or M × 3) blocks, unrolled and kept in registers, and no block of a state that is not
/// estimated is stored or multiplied. Only the upper blocks are computed; the lower are their
/// transposes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cov<const B: usize> {
    /// `p[r][c]`: block row r, block column c.
    p: [[Matrix3<f64>; B]; B],
}

/// Process noise per step: variances added to each block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// Orientation, rad².
    pub orientation: f64,
    /// Each lever-arm component, m² (ignored for known lever arms).
    pub lever: f64,
    /// Each bias component, (rad/s)².
    pub bias: f64,
    /// Each accelerometer-offset component, (m/s²)² (ignored when offsets are not estimated).
    pub accel_offset: f64,
}

impl ProcessNoise {
    fn of(&self, block: Block) -> f64 {
        match block {
            Block::Theta => self.orientation,
            Block::BiasA | Block::BiasB => self.bias,
            Block::LeverA | Block::LeverB => self.lever,
            Block::AccelA | Block::AccelB => self.accel_offset,
        }
    }
}

/// State and covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeFilter {
    /// b's frame → a's frame.
    pub q: UnitQuaternion<f64>,
    /// Lever arm of sensor a (joint centre → sensor, a frame), m.
    pub r_a: Vector3<f64>,
    /// Lever arm of sensor b (b frame), m.
    pub r_b: Vector3<f64>,
    /// Gyro bias of sensor a, rad/s.
    pub bias_a: Vector3<f64>,
    /// Gyro bias of sensor b, rad/s.
    pub bias_b: Vector3<f64>,
    /// Accelerometer offset of sensor a (a frame), m/s²: removed from its specific force.
    pub offset_a: Vector3<f64>,
    /// Accelerometer offset of sensor b (b frame), m/s².
    pub offset_b: Vector3<f64>,
    layout: Layout,
    p: Covariance,
}

impl RelativeFilter {
    /// Start at `q` with orientation sigma `sigma_rad`, lever-arm sigma `sigma_lever`
    /// (0: the lever arms are known and never change), bias sigma `sigma_bias` and
    /// accelerometer-offset sigma `sigma_offset` (0: offsets not estimated).
    pub fn new(
        q: UnitQuaternion<f64>,
        r_a: Vector3<f64>,
        r_b: Vector3<f64>,
        sigma_rad: f64,
        sigma_lever: f64,
        sigma_bias: f64,
        sigma_offset: f64,
    ) -> RelativeFilter {
        let (levers, offsets) = (sigma_lever > 0.0, sigma_offset > 0.0);
        let layout = Layout::new(levers, offsets);
        let sigma = |block: Block| match block {
            Block::Theta => sigma_rad,
            Block::BiasA | Block::BiasB => sigma_bias,
            Block::LeverA | Block::LeverB => sigma_lever,
            Block::AccelA | Block::AccelB => sigma_offset,
        };
        let p = match (levers, offsets) {
            (false, false) => Covariance::Nine(Cov::diagonal(&layout, sigma)),
            (true, true) => Covariance::TwentyOne(Cov::diagonal(&layout, sigma)),
            _ => Covariance::Fifteen(Cov::diagonal(&layout, sigma)),
        };
        RelativeFilter {
            q,
            r_a,
            r_b,
            bias_a: Vector3::zeros(),
            bias_b: Vector3::zeros(),
            offset_a: Vector3::zeros(),
            offset_b: Vector3::zeros(),
            layout,
            p,
        }
    }

    /// Whether the block's states are estimated (else they stay as they are).
    pub fn estimates(&self, block: Block) -> bool {
        self.layout.of(block).is_some()
    }

    /// The block's variances (zero when it is not estimated): what the tests below check.
    #[cfg(test)]
    pub(super) fn variance(&self, block: Block) -> Vector3<f64> {
        let Some(i) = self.layout.of(block) else {
            return Vector3::zeros();
        };
        match &self.p {
            Covariance::Nine(c) => c.p[i][i].diagonal(),
            Covariance::Fifteen(c) => c.p[i][i].diagonal(),
            Covariance::TwentyOne(c) => c.p[i][i].diagonal(),
        }
    }

    /// Propagate over one step with both sensors' measured rates (biases removed here):
    /// `q ← Exp(−ω_a dt) ⊗ q ⊗ Exp(ω_b dt)`. The a-frame error turns with a's frame and picks
    /// up the bias errors: `δθ ← Aᵀ δθ + dt (δb_a − q δb_b)`.
    pub fn predict(
        &mut self,
        rate_a: &Vector3<f64>,
        rate_b: &Vector3<f64>,
        dt: f64,
        noise: &ProcessNoise,
    ) {
        let step_a = exp(&((rate_a - self.bias_a) * dt));
        let step_b = exp(&((rate_b - self.bias_b) * dt));
        let rot: Matrix3<f64> = self.q.to_rotation_matrix().into_inner();
        self.q = step_a.inverse() * self.q * step_b;
        let at: Matrix3<f64> = step_a.to_rotation_matrix().into_inner().transpose();
        let layout = &self.layout;
        match &mut self.p {
            Covariance::Nine(c) => c.propagate(layout, &at, &rot, dt, noise),
            Covariance::Fifteen(c) => c.propagate(layout, &at, &rot, dt, noise),
            Covariance::TwentyOne(c) => c.propagate(layout, &at, &rot, dt, noise),
        }
    }

    /// Correct with a measurement. Returns false (state unchanged) if the innovation
    /// covariance is singular or the correction not finite.
    pub fn update<const M: usize>(&mut self, z: &Measurement<M>) -> bool {
        let (h, innovation, var) = (&z.h, &z.innovation, &z.var);
        let layout = self.layout;
        match &mut self.p {
            Covariance::Nine(c) => c
                .correct(&layout, h, innovation, var)
                .map(|dx| self.apply(&dx)),
            Covariance::Fifteen(c) => c
                .correct(&layout, h, innovation, var)
                .map(|dx| self.apply(&dx)),
            Covariance::TwentyOne(c) => c
                .correct(&layout, h, innovation, var)
                .map(|dx| self.apply(&dx)),
        }
        .is_some()
    }

    /// Add a correction `δx` (the estimated blocks, in layout order) to the state.
    fn apply<const B: usize>(&mut self, dx: &[Vector3<f64>; B]) {
        // θ and the biases are always the first three blocks.
        self.q = exp(&dx[0]) * self.q;
        self.bias_a += dx[1];
        self.bias_b += dx[2];
        if B == 3 {
            return;
        }
        if let (Some(a), Some(b)) = (self.layout.of(Block::LeverA), self.layout.of(Block::LeverB)) {
            self.r_a += dx[a];
            self.r_b += dx[b];
        }
        if let (Some(a), Some(b)) = (self.layout.of(Block::AccelA), self.layout.of(Block::AccelB)) {
            self.offset_a += dx[a];
            self.offset_b += dx[b];
        }
    }
}

impl<const B: usize> Cov<B> {
    /// A diagonal covariance of each estimated block's `sigma`.
    fn diagonal(layout: &Layout, sigma: impl Fn(Block) -> f64) -> Cov<B> {
        let mut p = [[Matrix3::zeros(); B]; B];
        for block in Block::ALL {
            if let Some(i) = layout.of(block) {
                let s = sigma(block);
                p[i][i] = Matrix3::identity() * (s * s);
            }
        }
        Cov { p }
    }

    /// `P ← F P Fᵀ + Q` where F is the identity but for the δθ block row
    /// `[Aᵀ, dt I, −dt q, 0 …]` (θ, b_a, b_b the first three blocks; `at` = Aᵀ, `rot` = q):
    /// only the δθ block row and column change.
    fn propagate(
        &mut self,
        layout: &Layout,
        at: &Matrix3<f64>,
        rot: &Matrix3<f64>,
        dt: f64,
        noise: &ProcessNoise,
    ) {
        let p = &mut self.p;
        // T = F_θ P, block by block.
        let mut t = [Matrix3::zeros(); B];
        for (c, tc) in t.iter_mut().enumerate() {
            *tc = at * p[0][c] + (p[1][c] - rot * p[2][c]) * dt;
        }
        for (c, tc) in t.iter().enumerate() {
            p[0][c] = *tc;
            p[c][0] = tc.transpose();
        }
        // The corner `T₀ A + dt (T₁ − T₂ qᵀ)` is symmetric: its upper triangle, mirrored.
        for c in 0..3 {
            for r in 0..=c {
                let row = |m: &Matrix3<f64>, n: &Matrix3<f64>| {
                    m[(r, 0)] * n[(c, 0)] + m[(r, 1)] * n[(c, 1)] + m[(r, 2)] * n[(c, 2)]
                };
                let v = row(&t[0], at) + (t[1][(r, c)] - row(&t[2], rot)) * dt;
                p[0][0][(r, c)] = v;
                p[0][0][(c, r)] = v;
            }
        }
        // θ and the biases are always the first three blocks.
        for j in 0..3 {
            p[0][0][(j, j)] += noise.orientation;
            p[1][1][(j, j)] += noise.bias;
            p[2][2][(j, j)] += noise.bias;
        }
        if B > 3 {
            for block in &Block::ALL[3..] {
                if let Some(i) = layout.of(*block) {
                    let v = noise.of(*block);
                    for j in 0..3 {
                        p[i][i][(j, j)] += v;
                    }
                }
            }
        }
    }

    /// The Kalman correction `δx = K y`, `K = P Hᵀ S⁻¹`, `S = H P Hᵀ + R`, and
    /// `P ← P − K (H P)`, block by block: `(H P)_c = Σ_b H_b P_bc` over H's non-zero blocks of
    /// estimated states, `K_cᵀ = S⁻¹ (H P)_c`, and only the upper blocks of P computed (f64
    /// keeps P positive; the Joseph form would cost four times the multiplications). `None`
    /// (nothing changed) if S is singular or the correction not finite.
    fn correct<const M: usize>(
        &mut self,
        layout: &Layout,
        h: &Jacobian<M>,
        innovation: &SVector<f64, M>,
        var: &SVector<f64, M>,
    ) -> Option<[Vector3<f64>; B]> {
        let p = &mut self.p;
        // H's non-zero blocks of estimated states, in the covariance's block order: θ and the
        // biases always the first three (no look-up, so the 9-state filter's are known to the
        // compiler), the others where the layout puts them.
        let mut blocks: [Option<&SMatrix<f64, M, 3>>; B] = [None; B];
        blocks[0] = h.get(Block::Theta);
        blocks[1] = h.get(Block::BiasA);
        blocks[2] = h.get(Block::BiasB);
        if B > 3 {
            for block in &Block::ALL[3..] {
                if let (Some(hb), Some(b)) = (h.get(*block), layout.of(*block)) {
                    blocks[b] = Some(hb);
                }
            }
        }
        let mut hp = [SMatrix::<f64, M, 3>::zeros(); B];
        let mut first = true;
        for (b, hb) in blocks.iter().enumerate() {
            if let Some(hb) = hb {
                for (c, out) in hp.iter_mut().enumerate() {
                    if first {
                        *out = product(hb, &p[b][c]);
                    } else {
                        *out += product(hb, &p[b][c]);
                    }
                }
                first = false;
            }
        }
        let mut s = SMatrix::<f64, M, M>::from_diagonal(var);
        for (b, hb) in blocks.iter().enumerate() {
            if let Some(hb) = hb {
                s += hp[b] * hb.transpose();
            }
        }
        let s_inv = s.try_inverse()?;
        let mut gain = [SMatrix::<f64, M, 3>::zeros(); B];
        let mut dx = [Vector3::zeros(); B];
        for c in 0..B {
            gain[c] = s_inv * hp[c];
            dx[c] = gain[c].transpose() * innovation;
        }
        if !dx.iter().all(|d| d.iter().all(|v| v.is_finite())) {
            return None;
        }
        for r in 0..B {
            sub_symmetric_product(&mut p[r][r], &hp[r], &gain[r]);
            for c in r + 1..B {
                sub_transposed_product(&mut p[r][c], &hp[r], &gain[c]);
                p[c][r] = p[r][c].transpose();
            }
        }
        Some(dx)
    }
}

/// `a b`, written out: nalgebra's generic product of small fixed blocks is not unrolled.
#[inline(always)]
fn product<const M: usize>(a: &SMatrix<f64, M, 3>, b: &Matrix3<f64>) -> SMatrix<f64, M, 3> {
    SMatrix::<f64, M, 3>::from_fn(|m, c| {
        a[(m, 0)] * b[(0, c)] + a[(m, 1)] * b[(1, c)] + a[(m, 2)] * b[(2, c)]
    })
}

/// `(aᵀ b)[r, c]`, column r of `a` by column c of `b`. Summed from the first product, not
/// from 0.0: `0.0 + x` is not `x` for `x = −0.0`, so the compiler would keep that addition.
#[inline(always)]
fn column_dot<const M: usize>(
    a: &SMatrix<f64, M, 3>,
    r: usize,
    b: &SMatrix<f64, M, 3>,
    c: usize,
) -> f64 {
    let mut d = a[(0, r)] * b[(0, c)];
    for m in 1..M {
        d += a[(m, r)] * b[(m, c)];
    }
    d
}

/// `out −= aᵀ b` for a diagonal block, whose product is symmetric: the upper triangle
/// computed, the lower mirrored (P stays exactly symmetric).
#[inline(always)]
fn sub_symmetric_product<const M: usize>(
    out: &mut Matrix3<f64>,
    a: &SMatrix<f64, M, 3>,
    b: &SMatrix<f64, M, 3>,
) {
    for c in 0..3 {
        for r in 0..=c {
            let d = column_dot(a, r, b, c);
            out[(r, c)] -= d;
            out[(c, r)] = out[(r, c)];
        }
    }
}

/// `out −= aᵀ b` for two M × 3 blocks, written out.
#[inline(always)]
fn sub_transposed_product<const M: usize>(
    out: &mut Matrix3<f64>,
    a: &SMatrix<f64, M, 3>,
    b: &SMatrix<f64, M, 3>,
) {
    for c in 0..3 {
        for r in 0..3 {
            let d = column_dot(a, r, b, c);
            out[(r, c)] -= d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn none() -> ProcessNoise {
        ProcessNoise {
            orientation: 0.0,
            lever: 0.0,
            bias: 0.0,
            accel_offset: 0.0,
        }
    }

    #[test]
    fn predict_composes_both_rates() {
        let mut f = RelativeFilter::new(
            UnitQuaternion::identity(),
            Vector3::zeros(),
            Vector3::zeros(),
            0.1,
            0.0,
            0.0,
            0.0,
        );
        // Both sensors turning together about the same axis: the relative orientation stays.
        let w = Vector3::new(0.0, 0.0, 1.0);
        for _ in 0..100 {
            f.predict(&w, &w, 0.01, &none());
        }
        assert!(f.q.angle() < 1e-5);
        // Only b turning: b's frame turns in a's by the same angle.
        f.predict(&Vector3::zeros(), &(w * 50.0), 0.01, &none());
        assert!((f.q.angle() - 0.5).abs() < 1e-5);
    }

    #[test]
    fn layout_holds_only_the_estimated_blocks() {
        let f = |lever: f64, offset: f64| {
            RelativeFilter::new(
                UnitQuaternion::identity(),
                Vector3::zeros(),
                Vector3::zeros(),
                0.1,
                lever,
                0.01,
                offset,
            )
        };
        let given = f(0.0, 0.0);
        assert!(matches!(given.p, Covariance::Nine(_)));
        assert!(!given.estimates(Block::LeverA) && !given.estimates(Block::AccelB));
        assert_eq!(given.variance(Block::BiasB), Vector3::repeat(1e-4));
        let offsets = f(0.0, 0.5);
        assert!(matches!(offsets.p, Covariance::Fifteen(_)));
        assert_eq!(offsets.variance(Block::AccelB), Vector3::repeat(0.25));
        assert_eq!(offsets.variance(Block::LeverA), Vector3::zeros());
        let all = f(0.2, 0.5);
        assert!(matches!(all.p, Covariance::TwentyOne(_)));
        assert_eq!(all.layout.of(Block::AccelB), Some(6));
        assert!((all.variance(Block::LeverB) - Vector3::repeat(0.04)).norm() < 1e-15);
    }

    #[test]
    fn a_direct_measurement_of_one_block_moves_only_it_and_shrinks_its_variance() {
        let mut f = RelativeFilter::new(
            UnitQuaternion::identity(),
            Vector3::zeros(),
            Vector3::zeros(),
            0.1,
            0.2,
            0.01,
            0.0,
        );
        // Lever arm a measured directly as (0.1, 0, 0) with a 1-cm sigma.
        let mut h = Jacobian::<3>::default();
        h.set(Block::LeverA, Matrix3::identity());
        let y = Vector3::new(0.1, 0.0, 0.0);
        let var = SVector::<f64, 3>::repeat(1e-4);
        assert!(f.update(&Measurement {
            h,
            innovation: y,
            var
        }));
        // Gain 0.04 / (0.04 + 1e-4) on an uncorrelated block; nothing else moves.
        assert!((f.r_a.x - 0.1 * 0.04 / 0.0401).abs() < 1e-12);
        assert_eq!(f.r_b, Vector3::zeros());
        assert_eq!(f.q, UnitQuaternion::identity());
        let v = f.variance(Block::LeverA);
        assert!((v.x - 0.04 * 1e-4 / 0.0401).abs() < 1e-12);
        // An update of a block that is not estimated is ignored and changes nothing.
        let mut h = Jacobian::<3>::default();
        h.set(Block::AccelA, Matrix3::identity());
        let before = f;
        f.update(&Measurement {
            h,
            innovation: y,
            var,
        });
        assert_eq!(f.q, before.q);
        assert_eq!(f.r_a, before.r_a);
    }
}
