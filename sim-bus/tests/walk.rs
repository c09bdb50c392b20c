//! The walk's truth is exact: integrated angular velocity reproduces the segment orientations,
//! differentiated positions the analytic velocity and acceleration, across stance changes and
//! turns.

use sim_bus::skeleton::Segment;
use sim_bus::walk::Walk;
use sim_bus::wearer::Wearer;

mod support;
use support::{board, integrate};

#[test]
fn walk_truth_is_consistent() {
    for w in [Walk::default(), Walk::for_wearer(&Wearer::drawn(3, 1.60))] {
        for seg in Segment::ALL {
            let b = seg.index();
            let q = integrate(&w, b, 0.0, 60.0, 1e-3);
            let err = q.angle_to(board(&w, b, 60.0).quat()).to_degrees();
            assert!(err < 0.01, "{seg:?}: {err}° after 60 s");
        }
        // Short steps: near touch-down the knee's jerk is ~10⁴ rad/s³ (central differences err
        // by h²/6 of it).
        let h = 5e-5;
        for seg in Segment::ALL {
            let b = seg.index();
            for k in 0..650 {
                let t = 0.05 + k as f64 * 0.1;
                let (p0, p1, p2) = (
                    board(&w, b, t - h).position,
                    board(&w, b, t).position,
                    board(&w, b, t + h).position,
                );
                let s = board(&w, b, t);
                let acc = (p2 - p1 * 2.0 + p0) * (1.0 / (h * h));
                let vel = (p2 - p0) * (1.0 / (2.0 * h));
                assert!(
                    (acc - s.acceleration).norm() < 1e-2 * (1.0 + s.acceleration.norm()),
                    "{seg:?} t={t}: {acc:?} vs {:?}",
                    s.acceleration
                );
                assert!(
                    (vel - s.velocity).norm() < 1e-5 * (1.0 + s.velocity.norm()),
                    "{seg:?} t={t}: {vel:?} vs {:?}",
                    s.velocity
                );
            }
        }
    }
}
