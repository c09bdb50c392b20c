//! Compass frame switching (thesis sec. 3.1.3): level, and upright front when the board's
//! |pitch| passes 60°, back below 50° (the hysteresis of the [`super`] module docs).

use protocol::CompassFrame;

use crate::hmc6343::{Heading, Orientation};

/// Switch to upright front above this |pitch|, tenths of a degree (thesis sec. 3.1.3).
pub const UPRIGHT_ABOVE_DECIDEG: i16 = 600;
/// Switch back to level below this board |pitch|, tenths of a degree (see the module docs).
pub const LEVEL_BELOW_DECIDEG: i16 = 500;
/// The compass frame matching a driver orientation.
pub const fn frame_of(orientation: Orientation) -> CompassFrame {
    match orientation {
        Orientation::Level => CompassFrame::Level,
        Orientation::UprightSideways => CompassFrame::UprightSideways,
        Orientation::UprightFront => CompassFrame::UprightFront,
    }
}

/// The board's |pitch| in tenths of a degree from words read in `orientation` (module docs).
pub fn board_pitch_decideg(orientation: Orientation, h: &Heading) -> i16 {
    match orientation {
        Orientation::Level => h.pitch.saturating_abs(),
        Orientation::UprightFront => {
            let rad = |deci: i16| f32::from(deci) * (core::f32::consts::PI / 1800.0);
            let s = (libm::cosf(rad(h.pitch)) * libm::cosf(rad(h.roll))).abs();
            let p = libm::asinf(s.min(1.0)) * (1800.0 / core::f32::consts::PI);
            p as i16
        }
        // Upright sideways keeps the board's x as the virtual forward axis, so its pitch word
        // is the board's pitch (the garment never selects this frame).
        Orientation::UprightSideways => h.pitch.saturating_abs(),
    }
}

/// The orientation the compass should be in after reading `h` in `current` (thesis sec.
/// 3.1.3, with the hysteresis of the module docs).
pub fn next_orientation(current: Orientation, h: &Heading) -> Orientation {
    let pitch = board_pitch_decideg(current, h);
    match current {
        Orientation::UprightFront if pitch < LEVEL_BELOW_DECIDEG => Orientation::Level,
        Orientation::UprightFront => Orientation::UprightFront,
        _ if pitch > UPRIGHT_ABOVE_DECIDEG => Orientation::UprightFront,
        other => other,
    }
}
