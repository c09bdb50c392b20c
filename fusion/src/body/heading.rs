//! Limb headings kept through the joints (issue 17). Each board's own filter gives its
//! orientation with a heading from its own compass; indoors, steel near the floor and a phone in
//! a pocket turn those headings apart and the figure's limbs with them. Here each limb's
//! heading is instead carried from its parent's through the joint between them: a
//! [`JointEstimator`] on the two boards (gyros and accelerometers only; hinge for elbows and
//! knees, ball for shoulders and hips) gives the child board's orientation in the parent's, so
//! `q_child = q_parent ⊗ q_rel`. Only the heading is taken from that chain: the child keeps its
//! own filter's inclination (its accelerometer's), turned about the vertical onto the chain's
//! heading.
//!
//! Where the figure's heading comes from ([`HeadingMode`]):
//! - [`HeadingMode::Compass`]: every board's own filter (compass), as before;
//! - [`HeadingMode::Joints`]: the torso's filter — the board highest above the floor and
//!   farthest from pockets — and every limb through its joints, each limb's chain heading
//!   drawn slowly towards the limb's own compass wherever the two agree (a consensus gate:
//!   a compass bent by a phone or steel disagrees with the chain and is left out, one that
//!   agrees removes the chain's slow drift);
//! - [`HeadingMode::NoCompass`]: no compass at all: the torso's heading is its gyro integrated
//!   from the start (its inclination still from its filter), so the whole figure's heading
//!   drifts freely with the torso gyro's bias while the limbs stay together.
//!
//! The HMC6343 reports heading, pitch and roll only, not the field vector, so a test of the
//! field's magnitude and dip against a reference cannot be made with the thesis' boards; the
//! torso's filter rejects disturbances by its own innovation test.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::{BodyDimensions, Segment};
use crate::joint::{
    InvalidJointConfig, JointConfig, JointDof, JointEstimator, JointSampleError, LeverArms,
    SensorSample,
};

/// Where the figure's headings come from (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(rename_all = "kebab-case"))]
pub enum HeadingMode {
    /// Each board's own compass.
    #[default]
    Compass,
    /// The torso's compass; limbs through their joints.
    Joints,
    /// No compass: the torso's gyro, limbs through their joints (absolute heading drifts).
    NoCompass,
}

/// One board at one tick: its filter's orientation and the sample it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardReading {
    /// Board → ENU, from the board's own filter.
    pub orientation: UnitQuaternion<f32>,
    /// Angular rate, rad/s, board axes.
    pub gyro: [f32; 3],
    /// Specific force, m/s², board axes.
    pub accel: [f32; 3],
}

/// The eight joints, parent before child: (parent, child, constraint).
pub const LINKS: [(Segment, Segment, JointDof); 8] = [
    (Segment::Torso, Segment::LeftUpperArm, JointDof::Ball),
    (Segment::LeftUpperArm, Segment::LeftForearm, JointDof::Hinge),
    (Segment::Torso, Segment::RightUpperArm, JointDof::Ball),
    (
        Segment::RightUpperArm,
        Segment::RightForearm,
        JointDof::Hinge,
    ),
    (Segment::Torso, Segment::LeftThigh, JointDof::Ball),
    (Segment::LeftThigh, Segment::LeftShin, JointDof::Hinge),
    (Segment::Torso, Segment::RightThigh, JointDof::Ball),
    (Segment::RightThigh, Segment::RightShin, JointDof::Hinge),
];

/// Where the boards are sewn: along each segment from the joint it hangs from (the torso: from
/// the hip line) as a fraction of its length, and out from the segment's axis on its front, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardSites {
    /// Torso board along the torso (hip line → shoulder line), fraction.
    pub torso_along: f32,
    /// Limb boards along their segments, fraction.
    pub limb_along: f32,
    /// Out from the axis on the front: torso, arms, legs, m.
    pub surface: [f32; 3],
}

impl BoardSites {
    /// The garment's boards (sim-bus `Skeleton::default_mount`, as sewn): the torso board at
    /// ¾ of the torso, limb boards mid-segment; 12 cm out from the torso's axis, 5 cm from
    /// the arms', 7 cm from the legs'.
    pub const GARMENT: BoardSites = BoardSites {
        torso_along: 0.75,
        limb_along: 0.5,
        surface: [0.12, 0.05, 0.07],
    };

    /// The joint centre → board lever arms of the eight joints ([`LINKS`] order), each in its
    /// board's frame, for a figure of `dims` whose boards sit at `board_to_segment` (by
    /// [`Segment::index`]). Segment frames as [`super`]: x along the segment away from the
    /// joint it hangs from (torso: up), y = z × x, z out of the front.
    pub fn lever_arms(
        &self,
        dims: &BodyDimensions,
        board_to_segment: &[UnitQuaternion<f32>; 9],
    ) -> [LeverArms; 8] {
        let board = |s: Segment| -> Vector3<f32> {
            let (along, surface) = match s {
                Segment::Torso => (self.torso_along, self.surface[0]),
                Segment::LeftUpperArm
                | Segment::RightUpperArm
                | Segment::LeftForearm
                | Segment::RightForearm => (self.limb_along, self.surface[1]),
                _ => (self.limb_along, self.surface[2]),
            };
            Vector3::new(along * dims.length(s), 0.0, surface)
        };
        // Each joint in its parent's segment frame (the torso's origin on the hip line).
        let (t, w, h) = (
            dims.torso_length,
            dims.shoulder_width / 2.0,
            dims.hip_width / 2.0,
        );
        let joint_in_parent = |c: Segment, p: Segment| -> Vector3<f32> {
            match c {
                Segment::LeftUpperArm => Vector3::new(t, -w, 0.0),
                Segment::RightUpperArm => Vector3::new(t, w, 0.0),
                Segment::LeftThigh => Vector3::new(0.0, -h, 0.0),
                Segment::RightThigh => Vector3::new(0.0, h, 0.0),
                _ => Vector3::new(dims.length(p), 0.0, 0.0),
            }
        };
        core::array::from_fn(|k| {
            let (p, c, _) = LINKS[k];
            let in_board = |s: Segment, v: Vector3<f32>| {
                let r = board_to_segment[s.index()].inverse() * v;
                [r.x, r.y, r.z]
            };
            LeverArms {
                a: in_board(p, board(p) - joint_in_parent(c, p)),
                b: in_board(c, board(c)),
            }
        })
    }
}

/// The joint estimators' configuration in the body: the garment's accelerometers carry
/// datasheet calibration unless jig-calibrated, so their offsets are estimated.
pub const KEEPER_JOINTS: JointConfig = JointConfig::UNCALIBRATED_ACCEL;

/// The rotation about the world vertical closest to `q` (the twist of its swing-twist
/// decomposition about z); identity if `q` is a half-turn about a horizontal axis.
pub fn twist_about_vertical(q: &UnitQuaternion<f32>) -> UnitQuaternion<f32> {
    let (w, z) = (q.w, q.k);
    let n = libm::sqrtf(w * w + z * z);
    if n < 1e-6 {
        return UnitQuaternion::identity();
    }
    UnitQuaternion::new_unchecked(Quaternion::new(w / n, 0.0, 0.0, z / n))
}

/// `own` turned about the vertical onto `target`'s heading (inclination kept).
pub fn with_heading_of(
    own: &UnitQuaternion<f32>,
    target: &UnitQuaternion<f32>,
) -> UnitQuaternion<f32> {
    twist_about_vertical(&(target * own.inverse())) * own
}

/// Keeps the figure's headings (module docs). Fixed size; lever arms are estimated online.
///
/// The wearer stands still for the first `settle_s` seconds (as for the thesis' still tests,
/// sec. 3.4.4): the boards' mean rates then are their gyro offsets, removed from every later
/// sample (the LPR530AL's unit-to-unit zero-rate spread is several °/s, more than the joint
/// estimators' bias states are sized for). Until then the boards' own filters are passed on.
#[derive(Debug, Clone)]
pub struct HeadingKeeper {
    mode: HeadingMode,
    joints: [JointEstimator; 8],
    /// The torso's gyro-carried orientation (no-compass mode).
    torso: Option<UnitQuaternion<f32>>,
    started: bool,
    settle_s: f32,
    settled_s: f32,
    /// Sums of each board's rates over the still start, then their means.
    offsets: [Vector3<f32>; 9],
    still_ticks: u32,
    /// Per limb ([`LINKS`] order): the heading correction about the vertical applied to its
    /// chain, rad, learnt from its compass through the gate.
    corrections: [f32; 8],
    gate: CompassGate,
}

/// When and how fast a limb's own compass corrects its joint-kept heading
/// ([`HeadingMode::Joints`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompassGate {
    /// The compass is used while it is within this of the chain's heading, rad (0: never).
    pub agree_rad: f32,
    /// Time constant with which the chain follows an agreeing compass, s.
    pub tau_s: f32,
}

impl CompassGate {
    /// 15°: a few times the compass' own indoor-free error (2–5° RMS per limb in the clean
    /// field, `docs/joint.md`) and under the phone's and floor steel's 10–20°; 20 s, long
    /// against a stride so the chain, not the compass, carries the motion.
    pub const DEFAULT: CompassGate = CompassGate {
        agree_rad: 15.0 * core::f32::consts::PI / 180.0,
        tau_s: 20.0,
    };
    /// Limbs from the chain alone.
    pub const OFF: CompassGate = CompassGate {
        agree_rad: 0.0,
        tau_s: 1.0,
    };
}

/// Heading (rotation about the vertical) of `q`, rad in (−π, π].
fn heading_rad(q: &UnitQuaternion<f32>) -> f32 {
    let t = twist_about_vertical(q);
    2.0 * libm::atan2f(t.k, t.w)
}

/// `a` wrapped into (−π, π].
fn wrap(a: f32) -> f32 {
    libm::atan2f(libm::sinf(a), libm::cosf(a))
}

fn sample(b: &BoardReading, offset: &Vector3<f32>) -> SensorSample {
    let g = Vector3::from(b.gyro) - offset;
    SensorSample {
        gyro: [g.x, g.y, g.z],
        accel: b.accel,
    }
}

impl HeadingKeeper {
    /// A keeper in `mode` with the joint estimators' `config`; the wearer stands still for the
    /// first `settle_s` seconds. `lever_arms` ([`LINKS`] order, e.g. from
    /// [`BoardSites::lever_arms`]): `None` to estimate them online.
    pub fn new(
        mode: HeadingMode,
        config: JointConfig,
        settle_s: f32,
        lever_arms: Option<[LeverArms; 8]>,
    ) -> Result<HeadingKeeper, InvalidJointConfig> {
        let mut joints = [JointEstimator::new(config, JointDof::Ball, None)?; 8];
        for (k, (j, (_, _, dof))) in joints.iter_mut().zip(LINKS).enumerate() {
            *j = JointEstimator::new(config, dof, lever_arms.map(|l| l[k]))?;
        }
        Ok(HeadingKeeper {
            mode,
            joints,
            torso: None,
            started: false,
            settle_s: if settle_s.is_finite() {
                settle_s.max(0.0)
            } else {
                0.0
            },
            settled_s: 0.0,
            offsets: [Vector3::zeros(); 9],
            still_ticks: 0,
            corrections: [0.0; 8],
            gate: CompassGate::DEFAULT,
        })
    }

    /// Use `gate` for the limbs' compasses (joints mode; [`CompassGate::DEFAULT`] unless set).
    pub fn with_gate(mut self, gate: CompassGate) -> HeadingKeeper {
        self.gate = gate;
        self
    }

    /// Give the eight joints' lever arms anew ([`LINKS`] order), as after an N-pose re-take
    /// ([`JointEstimator::set_lever_arms`]); all or none are taken.
    pub fn set_lever_arms(
        &mut self,
        lever_arms: &[LeverArms; 8],
    ) -> Result<(), InvalidJointConfig> {
        let mut joints = self.joints;
        for (j, l) in joints.iter_mut().zip(lever_arms) {
            j.set_lever_arms(*l)?;
        }
        self.joints = joints;
        Ok(())
    }

    /// The eight joints' lever arms in use ([`LINKS`] order).
    pub fn lever_arms(&self) -> [LeverArms; 8] {
        self.joints.map(|j| j.lever_arms())
    }

    /// The mode.
    pub fn mode(&self) -> HeadingMode {
        self.mode
    }

    /// Take one tick of all nine boards (indexed by [`Segment::index`]), `dt` s after the
    /// previous, and return the nine board orientations (board → ENU) with the mode's headings.
    /// The first tick starts each joint from the boards' filters' relative orientation.
    pub fn update(
        &mut self,
        dt: f32,
        boards: &[BoardReading; 9],
    ) -> Result<[UnitQuaternion<f32>; 9], JointSampleError> {
        let own = core::array::from_fn(|i| boards[i].orientation);
        if self.mode == HeadingMode::Compass {
            return Ok(own);
        }
        if self.settled_s < self.settle_s {
            self.settled_s += dt;
            for (o, b) in self.offsets.iter_mut().zip(boards) {
                *o += Vector3::from(b.gyro);
            }
            self.still_ticks += 1;
            return Ok(own);
        }
        if !self.started {
            let n = self.still_ticks.max(1) as f32;
            for o in &mut self.offsets {
                *o /= n;
            }
            for (j, (p, c, _)) in self.joints.iter_mut().zip(LINKS) {
                let q0 = boards[p.index()].orientation.inverse() * boards[c.index()].orientation;
                j.start_from(q0);
            }
        }
        let mut rel = [UnitQuaternion::identity(); 8];
        for (k, (j, (p, c, _))) in self.joints.iter_mut().zip(LINKS).enumerate() {
            let (a, b) = (p.index(), c.index());
            rel[k] = j.update(
                dt,
                &sample(&boards[a], &self.offsets[a]),
                &sample(&boards[b], &self.offsets[b]),
            )?;
        }
        let torso = &boards[Segment::Torso.index()];
        let mut out = [UnitQuaternion::identity(); 9];
        out[0] = match self.mode {
            HeadingMode::NoCompass => {
                let carried = match self.torso {
                    Some(q) if self.started => {
                        let w = (Vector3::from(torso.gyro) - self.offsets[0]) * dt;
                        q * UnitQuaternion::from_scaled_axis(w)
                    }
                    _ => torso.orientation,
                };
                let q = with_heading_of(&torso.orientation, &carried);
                self.torso = Some(q);
                q
            }
            _ => torso.orientation,
        };
        self.started = true;
        let gated = self.mode == HeadingMode::Joints && self.gate.agree_rad > 0.0;
        for (k, (p, c, _)) in LINKS.iter().enumerate() {
            let own = &boards[c.index()].orientation;
            let chain = out[p.index()] * rel[k];
            let corrected =
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.corrections[k]) * chain;
            if gated {
                let gap = wrap(heading_rad(&(own * corrected.inverse())));
                if gap.abs() < self.gate.agree_rad {
                    let step = (dt / self.gate.tau_s).min(1.0);
                    self.corrections[k] = wrap(self.corrections[k] + step * gap);
                }
            }
            out[c.index()] = with_heading_of(own, &corrected);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_swap_keeps_inclination() {
        let own = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let target = UnitQuaternion::from_euler_angles(0.3, -0.2, -0.4);
        let q = with_heading_of(&own, &target);
        // Same inclination: the board's z axis makes the same angle with the vertical.
        let up = |q: &UnitQuaternion<f32>| (q.inverse() * Vector3::z()).z;
        assert!((up(&q) - up(&own)).abs() < 1e-5);
        assert!(q.angle_to(&target) < 1e-4, "{}", q.angle_to(&target));
    }

    /// A still figure whose left thigh's compass creeps 5° off after the start and whose right
    /// thigh's jumps 40° (a phone): joints mode follows the first (the compass agrees with the
    /// chain) over the gate's 20-s time constant, and ignores the second.
    #[test]
    fn the_gate_follows_an_agreeing_compass_only() {
        let mut k = HeadingKeeper::new(HeadingMode::Joints, KEEPER_JOINTS, 1.0, None).unwrap();
        let level = BoardReading {
            orientation: UnitQuaternion::identity(),
            gyro: [0.0; 3],
            accel: [0.0, 0.0, 9.81],
        };
        let turned = |deg: f32| BoardReading {
            orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians()),
            ..level
        };
        let (lt, rt) = (Segment::LeftThigh.index(), Segment::RightThigh.index());
        let dt = 0.02;
        let mut out = [UnitQuaternion::identity(); 9];
        for i in 0..3100 {
            let mut boards = [level; 9];
            if i > 100 {
                boards[lt] = turned(5.0);
                boards[rt] = turned(40.0);
            }
            out = k.update(dt, &boards).unwrap();
        }
        let heading = |q: &UnitQuaternion<f32>| heading_rad(q).to_degrees();
        // 60 s at 20 s: 5° · (1 − e⁻³) = 4.75°.
        assert!(
            (heading(&out[lt]) - 4.75).abs() < 0.3,
            "{}",
            heading(&out[lt])
        );
        assert!(heading(&out[rt]).abs() < 0.5, "{}", heading(&out[rt]));
    }

    #[test]
    fn compass_mode_passes_the_filters_through() {
        let mut k =
            HeadingKeeper::new(HeadingMode::Compass, JointConfig::DEFAULT, 1.0, None).unwrap();
        let b = BoardReading {
            orientation: UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            gyro: [0.0; 3],
            accel: [0.0, 0.0, 9.81],
        };
        let out = k.update(0.02, &[b; 9]).unwrap();
        assert!(out.iter().all(|q| q.angle_to(&b.orientation) < 1e-6));
    }
}
