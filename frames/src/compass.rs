//! The HMC6343's own computation: heading, pitch and roll from its accelerometer and
//! magnetometer (tilt compensation), in any of its three orientation frames. `sim-bus`'s compass
//! model and `tier2 fuse`'s compass emulation both call [`tilt_compensate`], so the simulated part
//! and the emulated one agree by construction. Conventions: `docs/frames.md`.

use protocol::{CompassFrame, CompassWords};

/// Heading, pitch, roll in radians: heading in [0, 2π), pitch in [−π/2, π/2], roll in (−π, π].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingPitchRoll {
    /// Clockwise from magnetic north.
    pub heading: f32,
    /// Positive when the (virtual) board's x axis rises.
    pub pitch: f32,
    /// Twist about x, positive when +y rises.
    pub roll: f32,
}

/// Express a board-frame vector in the axes of a compass frame's virtual board
/// (`docs/frames.md`, table of compass frames).
pub fn board_to_frame(v: [f32; 3], frame: CompassFrame) -> [f32; 3] {
    let [x, y, z] = v;
    match frame {
        CompassFrame::Level => [x, y, z],
        // forward +x, left −z, up +y
        CompassFrame::UprightSideways => [x, -z, y],
        // forward +z, left +y, up −x
        CompassFrame::UprightFront => [z, y, -x],
    }
}

/// Express a vector given in a compass frame's virtual-board axes in board axes (the inverse of
/// [`board_to_frame`]).
pub fn frame_to_board(v: [f32; 3], frame: CompassFrame) -> [f32; 3] {
    let [f, l, u] = v;
    match frame {
        CompassFrame::Level => [f, l, u],
        CompassFrame::UprightSideways => [f, u, -l],
        CompassFrame::UprightFront => [-u, l, f],
    }
}

/// Tilt-compensated heading, pitch and roll from specific force `accel` and magnetic field
/// `mag`, both in board axes (any units; only directions matter), reported in `frame`.
///
/// Returns `None` when either vector is zero or not finite. Near pitch ±90° roll and heading are
/// ill-conditioned, as on the real part (thesis Table 5.1).
pub fn tilt_compensate(
    accel: [f32; 3],
    mag: [f32; 3],
    frame: CompassFrame,
) -> Option<HeadingPitchRoll> {
    let finite = |v: &[f32; 3]| v.iter().all(|c| c.is_finite());
    let zero = |v: &[f32; 3]| v.iter().all(|c| *c == 0.0);
    if !finite(&accel) || !finite(&mag) || zero(&accel) || zero(&mag) {
        return None;
    }
    let [ax, ay, az] = board_to_frame(accel, frame);
    let [mx, my, mz] = board_to_frame(mag, frame);
    let roll = libm::atan2f(ay, az);
    let pitch = libm::atan2f(ax, libm::sqrtf(ay * ay + az * az));
    // m_L = Ry(−pitch)·Rx(roll)·m: undo roll, then pitch.
    let (sr, cr) = libm::sincosf(roll);
    let (sp, cp) = libm::sincosf(pitch);
    let my1 = my * cr - mz * sr;
    let mz1 = my * sr + mz * cr;
    let mlx = mx * cp - mz1 * sp;
    let mly = my1;
    let mut heading = libm::atan2f(mly, mlx);
    if heading < 0.0 {
        heading += core::f32::consts::TAU;
    }
    if heading >= core::f32::consts::TAU {
        heading -= core::f32::consts::TAU;
    }
    Some(HeadingPitchRoll {
        heading,
        pitch,
        roll,
    })
}

/// Quantise angles to the HMC6343's heading data words (tenths of a degree).
pub fn to_words(hpr: HeadingPitchRoll) -> CompassWords {
    let tenths = |rad: f32| libm::roundf(rad.to_degrees() * 10.0);
    let mut heading = tenths(hpr.heading) as i32;
    if heading >= 3600 {
        heading -= 3600;
    }
    CompassWords {
        heading: heading.clamp(0, 3599) as u16,
        pitch: (tenths(hpr.pitch) as i32).clamp(-900, 900) as i16,
        roll: (tenths(hpr.roll) as i32).clamp(-1800, 1800) as i16,
    }
}

/// Angles from the HMC6343's heading data words.
pub fn from_words(words: CompassWords) -> HeadingPitchRoll {
    let rad = |tenths: f32| (tenths / 10.0).to_radians();
    HeadingPitchRoll {
        heading: rad(words.heading as f32),
        pitch: rad(words.pitch as f32),
        roll: rad(words.roll as f32),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Board → ENU for (h, p, r), docs/frames.md: R = Rz(π/2 − h)·Ry(−p)·Rx(r).
    fn rotate(h: f32, p: f32, r: f32, v: [f32; 3]) -> [f32; 3] {
        let [x, y, z] = v;
        let (sr, cr) = r.sin_cos();
        let (y, z) = (y * cr - z * sr, y * sr + z * cr);
        let (sp, cp) = (-p).sin_cos();
        let (x, z) = (x * cp + z * sp, -x * sp + z * cp);
        let (sy, cy) = (core::f32::consts::FRAC_PI_2 - h).sin_cos();
        (x * cy - y * sy, x * sy + y * cy, z).into()
    }

    fn transpose_apply(h: f32, p: f32, r: f32, v: [f32; 3]) -> [f32; 3] {
        // R⁻¹·v via the columns of R.
        let c0 = rotate(h, p, r, [1.0, 0.0, 0.0]);
        let c1 = rotate(h, p, r, [0.0, 1.0, 0.0]);
        let c2 = rotate(h, p, r, [0.0, 0.0, 1.0]);
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        [dot(c0, v), dot(c1, v), dot(c2, v)]
    }

    #[test]
    fn recovers_known_attitudes_in_level_frame() {
        let inc = 65f32.to_radians();
        let field = [0.0, 50.0 * inc.cos(), -50.0 * inc.sin()];
        let up = [0.0, 0.0, 9.81];
        for &(h, p, r) in &[
            (0.0f32, 0.0f32, 0.0f32),
            (33.4, -0.3, 2.5),
            (120.0, 45.0, -30.0),
            (250.0, -60.0, 170.0),
            (359.0, 10.0, -179.0),
        ] {
            let (hr, pr, rr) = (h.to_radians(), p.to_radians(), r.to_radians());
            let a = transpose_apply(hr, pr, rr, up);
            let m = transpose_apply(hr, pr, rr, field);
            let got = tilt_compensate(a, m, CompassFrame::Level).unwrap();
            let dh = (got.heading.to_degrees() - h + 540.0).rem_euclid(360.0) - 180.0;
            assert!(
                dh.abs() < 0.01,
                "heading {h}: got {}",
                got.heading.to_degrees()
            );
            assert!((got.pitch.to_degrees() - p).abs() < 0.01);
            assert!((got.roll.to_degrees() - r).abs() < 0.01);
        }
    }

    #[test]
    fn frame_maps_are_inverse() {
        for frame in [
            CompassFrame::Level,
            CompassFrame::UprightSideways,
            CompassFrame::UprightFront,
        ] {
            let v = [1.0, 2.0, 3.0];
            assert_eq!(frame_to_board(board_to_frame(v, frame), frame), v);
        }
    }

    #[test]
    fn upright_front_is_level_when_limb_hangs_down() {
        // Board x straight down (an arm hanging), face (z) towards north: the virtual board of
        // the upright-front frame is level and faces north, where the level frame is at gimbal
        // lock.
        let a = [-9.81, 0.0, 0.0];
        let inc = 65f32.to_radians();
        let m = [50.0 * inc.sin(), 0.0, 50.0 * inc.cos()];
        let got = tilt_compensate(a, m, CompassFrame::UprightFront).unwrap();
        assert!(got.pitch.abs() < 1e-4 && got.roll.abs() < 1e-4);
        assert!(
            got.heading
                .to_degrees()
                .min(360.0 - got.heading.to_degrees())
                < 0.01
        );
    }

    #[test]
    fn refuses_degenerate_input() {
        assert!(tilt_compensate([0.0; 3], [1.0, 0.0, 0.0], CompassFrame::Level).is_none());
        assert!(
            tilt_compensate([0.0, 0.0, 1.0], [f32::NAN, 0.0, 0.0], CompassFrame::Level).is_none()
        );
    }

    #[test]
    fn words_round_trip() {
        let w = CompassWords {
            heading: 3599,
            pitch: -900,
            roll: 1800,
        };
        assert_eq!(to_words(from_words(w)), w);
    }
}
