//! The wearer's proportions as fractions of stature H, the one table the simulated wearers
//! (sim-bus `wearer`) and the estimator's figure (fusion `body::BodyDimensions::from_height`)
//! share, so that a mean wearer and the figure built from the same stature line up.
//!
//! Segment lengths are D. A. Winter, *Biomechanics and Motor Control of Human Movement* (4th
//! ed., table 4.1, after Drillis & Contini): upper arm 0.186 H, forearm 0.146 H, thigh
//! (hip–knee) 0.245 H, shin (knee–ankle) 0.246 H, ankle height 0.039 H. The pelvis-to-shoulder
//! line (0.286 H) and the joint-centre widths (shoulders 0.229 H, hips 0.103 H) are the
//! default skeleton's (0.50, 0.40, 0.18 m) at 1.75 m, since Winter's breadths are bony outer
//! breadths (0.259 H, 0.191 H), wider than the joint centres.

/// Fractions of stature H.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proportions {
    /// Pelvis centre to the shoulder line.
    pub torso: f64,
    /// Shoulder to elbow.
    pub upper_arm: f64,
    /// Elbow to wrist.
    pub forearm: f64,
    /// Hip to knee.
    pub thigh: f64,
    /// Knee to ankle.
    pub shin: f64,
    /// Shoulder joint spacing.
    pub shoulder_width: f64,
    /// Hip joint spacing.
    pub hip_width: f64,
    /// Ankle joint above the sole.
    pub ankle_height: f64,
}

/// Winter's means (module docs).
pub const WINTER: Proportions = Proportions {
    torso: 0.286,
    upper_arm: 0.186,
    forearm: 0.146,
    thigh: 0.245,
    shin: 0.246,
    shoulder_width: 0.229,
    hip_width: 0.103,
    ankle_height: 0.039,
};
