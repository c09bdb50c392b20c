//! A small Levenberg–Marquardt least-squares solver on fixed-size nalgebra matrices (no heap),
//! in f64. Marquardt's scaling (damping by diag(JᵀJ)) makes it indifferent to the units of the
//! parameters (mg/LSB next to mg).

use nalgebra::{SMatrix, SVector};

use super::FitError;

/// Solver limits.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LmOptions {
    pub max_iterations: usize,
    /// Stop when the relative cost decrease of an accepted step falls below this.
    pub cost_tolerance: f64,
    /// Reciprocal condition number of the (Jacobi-scaled) JᵀJ below which the fit is refused.
    pub min_rcond: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 200,
            cost_tolerance: 1e-15,
            min_rcond: 1e-10,
        }
    }
}

/// Result of a converged fit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LmResult<const N: usize> {
    pub params: SVector<f64, N>,
}

/// Minimise Σᵢ rᵢ(θ)² over `n` residuals. `residual(i, θ)` returns rᵢ and ∂rᵢ/∂θ.
pub(crate) fn levenberg_marquardt<const N: usize>(
    start: SVector<f64, N>,
    n: usize,
    options: LmOptions,
    mut residual: impl FnMut(usize, &SVector<f64, N>) -> (f64, SVector<f64, N>),
) -> Result<LmResult<N>, FitError> {
    if n < N {
        return Err(FitError::TooFewSamples { needed: N, got: n });
    }
    let mut normal = |theta: &SVector<f64, N>| {
        let mut jtj = SMatrix::<f64, N, N>::zeros();
        let mut jtr = SVector::<f64, N>::zeros();
        let mut cost = 0.0;
        for i in 0..n {
            let (r, j) = residual(i, theta);
            jtj.ger(1.0, &j, &j, 1.0);
            jtr.axpy(r, &j, 1.0);
            cost += r * r;
        }
        (jtj, jtr, cost)
    };
    let mut theta = start;
    let (mut jtj, mut jtr, mut cost) = normal(&theta);
    if !cost.is_finite() {
        return Err(FitError::NonFinite);
    }
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < options.max_iterations {
        iterations += 1;
        let mut a = jtj;
        for k in 0..N {
            // Marquardt damping; the floor keeps a zero column from making `a` singular.
            a[(k, k)] += lambda * jtj[(k, k)].max(1e-300);
        }
        let step = match a.cholesky() {
            Some(ch) => ch.solve(&(-jtr)),
            None => {
                lambda *= 10.0;
                if lambda > 1e16 {
                    break;
                }
                continue;
            }
        };
        let trial = theta + step;
        let (jtj_t, jtr_t, cost_t) = normal(&trial);
        if cost_t.is_finite() && cost_t <= cost {
            let decrease = (cost - cost_t) / cost.max(1e-300);
            theta = trial;
            jtj = jtj_t;
            jtr = jtr_t;
            cost = cost_t;
            lambda = (lambda / 10.0).max(1e-12);
            if decrease < options.cost_tolerance || cost == 0.0 {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e16 {
                break; // no downhill step left: at a minimum to working precision
            }
        }
    }
    // Refuse a solution the data do not determine: Jacobi-scale JᵀJ and check its conditioning.
    let mut d = SVector::<f64, N>::zeros();
    for k in 0..N {
        let v = jtj[(k, k)];
        if !(v.is_finite() && v > 0.0) {
            return Err(FitError::IllConditioned { rcond: 0.0 });
        }
        d[k] = 1.0 / libm::sqrt(v);
    }
    let scaled = SMatrix::<f64, N, N>::from_fn(|i, j| jtj[(i, j)] * d[i] * d[j]);
    // Estimate of the reciprocal condition number from the Cholesky factor's diagonal (exact for
    // diagonal matrices, and zero exactly when the matrix is singular).
    let rcond = match scaled.cholesky() {
        None => 0.0,
        Some(ch) => {
            let l = ch.l_dirty();
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            for k in 0..N {
                let v = l[(k, k)] * l[(k, k)];
                lo = lo.min(v);
                hi = hi.max(v);
            }
            if hi > 0.0 {
                lo / hi
            } else {
                0.0
            }
        }
    };
    if rcond.is_nan() || rcond < options.min_rcond {
        return Err(FitError::IllConditioned { rcond });
    }
    if !theta.iter().all(|v| v.is_finite()) {
        return Err(FitError::NonFinite);
    }
    Ok(LmResult { params: theta })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn fits_a_line_and_refuses_degenerate_data() {
        let xs = [0.0, 1.0, 2.0, 3.0];
        let r = levenberg_marquardt(Vector2::new(0.0, 0.0), 4, LmOptions::default(), |i, t| {
            (
                t[0] + t[1] * xs[i] - (1.0 + 2.0 * xs[i]),
                Vector2::new(1.0, xs[i]),
            )
        })
        .unwrap();
        assert!((r.params[0] - 1.0).abs() < 1e-9 && (r.params[1] - 2.0).abs() < 1e-9);
        // All samples at one x: slope and intercept are not separable.
        let e = levenberg_marquardt(Vector2::new(0.0, 0.0), 4, LmOptions::default(), |_, t| {
            (t[0] + t[1] - 3.0, Vector2::new(1.0, 1.0))
        });
        assert!(matches!(e, Err(FitError::IllConditioned { .. })), "{e:?}");
        let e = levenberg_marquardt(Vector2::new(0.0, 0.0), 1, LmOptions::default(), |_, _| {
            (0.0, Vector2::new(1.0, 1.0))
        });
        assert_eq!(e.err(), Some(FitError::TooFewSamples { needed: 2, got: 1 }));
    }
}
