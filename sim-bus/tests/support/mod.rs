//! Helpers shared by the truth tests: a board's truth and the orientation its angular
//! velocity integrates to.

use sim_bus::math::Quat;
use sim_bus::truth::{BodyState, Motion};

/// Board state (mount applied) of body `b` at `t`.
pub fn board<M: Motion>(m: &M, b: usize, t: f64) -> BodyState {
    m.default_mount(b).board_state(&m.body(b, t))
}

/// q̇ = ½ q ⊗ (0, ω_body): RK4 over [t0, t1] at step `h`, ω from the truth.
pub fn integrate<M: Motion>(m: &M, b: usize, t0: f64, t1: f64, h: f64) -> Quat {
    let f = |t: f64, q: Quat| {
        let w = board(m, b, t).omega_body();
        let d = q.mul_quat(Quat::new(0.0, w.x, w.y, w.z));
        Quat::new(0.5 * d.w, 0.5 * d.x, 0.5 * d.y, 0.5 * d.z)
    };
    let add = |q: Quat, d: Quat, k: f64| {
        Quat::new(q.w + k * d.w, q.x + k * d.x, q.y + k * d.y, q.z + k * d.z)
    };
    let mut q = board(m, b, t0).quat();
    let steps = ((t1 - t0) / h).round() as usize;
    for i in 0..steps {
        let t = t0 + i as f64 * h;
        let k1 = f(t, q);
        let k2 = f(t + h / 2.0, add(q, k1, h / 2.0));
        let k3 = f(t + h / 2.0, add(q, k2, h / 2.0));
        let k4 = f(t + h, add(q, k3, h));
        q = Quat::new(
            q.w + h / 6.0 * (k1.w + 2.0 * k2.w + 2.0 * k3.w + k4.w),
            q.x + h / 6.0 * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
            q.y + h / 6.0 * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y),
            q.z + h / 6.0 * (k1.z + 2.0 * k2.z + 2.0 * k3.z + k4.z),
        )
        .normalized();
    }
    q
}
