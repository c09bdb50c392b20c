//! Scripted motions with exact truth: the thesis' test rigs (ch. 5) and whole-garment sequences.
//!
//! | motion | bodies | length | what for |
//! |---|---|---|---|
//! | [`StillPose`] | 9 segments | configurable (60 s) | noise floors, bias, determinism |
//! | [`BikeWheelRig`] | 1 board | 7 × (5 s hold + 2 s move) | thesis Table 5.1 pitch steps |
//! | [`HingedJointRig`] | 2 boards | 20 × (5 s + 2 s) | thesis Table 5.2 joint |
//! | [`Yardstick`] | 1 board | 15 / 60 / 15 s | thesis sec. 5.2.2–5.2.4 optical-comparison tests |
//! | [`FullBodySequence`] | 9 segments | 64 s | walk with arm swing, arm raises, a squat |
//! | [`FastSequence`] | 9 segments | 12 s | peaks above 300 °/s (gyro 4× saturation) |
//! | [`OverTheTop`] | 1 board | 14 s | pitch through +90° and −90° (gimbal lock, frame switch) |
//!
//! Static rigs expose their holds through [`RigStep`]: the time window of each hold, the step's
//! nominal change (the thesis' table rows) and the exact heading/pitch/roll of each board then.

use crate::math::{Hpr, Mat3, Vec3};
use crate::skeleton::{LimbPose, Pose, Skeleton};
use crate::truth::{Ang, BodyState, Motion, Mount};

const DEG: f64 = core::f64::consts::PI / 180.0;

/// One static hold of a rig.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigStep {
    /// Hold starts (the board is still from here), s.
    pub start_s: f64,
    /// Hold ends, s.
    pub end_s: f64,
    /// Nominal heading change of this step, degrees (thesis table's Δheading column; 0 for the
    /// bike wheel).
    pub delta_heading_deg: f64,
    /// Nominal pitch change, degrees (the Δpitch column).
    pub delta_pitch_deg: f64,
    /// Exact board attitude during the hold, per rig body (unused entries are zero).
    pub expected: [Hpr; 2],
}

/// Keyframes `(i·step, values[i])`: each value is reached at the start of its hold.
fn hold_keys<const K: usize>(values: [f64; K], step: f64) -> [(f64, f64); K] {
    let mut keys = [(0.0, 0.0); K];
    for (i, v) in values.iter().enumerate() {
        keys[i] = (i as f64 * step, *v);
    }
    keys
}

/// Thesis sec. 5.1.1, Table 5.1: one board on a bike wheel, pitched in steps
/// 0, +30, +60, +90, −30, −60, −90° from its start attitude, held still at each.
///
/// Body 0 is the wheel (origin at the hub, rotating about its horizontal axle); the board sits
/// [`BikeWheelRig::radius`] from the hub with the start roll as its mounting twist, so its
/// attitude during a hold is exactly (start heading, start pitch + Δ, start roll).
#[derive(Debug, Clone, PartialEq)]
pub struct BikeWheelRig {
    /// Start attitude; default the thesis' start row (33.38°, −0.28°, 2.45°).
    pub start: Hpr,
    /// Hold per step, s (default 5).
    pub hold_s: f64,
    /// Move between steps, s (default 2).
    pub move_s: f64,
    /// Hub to board, m (default 0.25).
    pub radius: f64,
    /// Hub position, ENU m (default 1 m up).
    pub hub: Vec3,
    steps: [RigStep; 7],
}

/// The Table 5.1 pitch changes, degrees, in the thesis' order.
pub const TABLE_5_1_PITCH_STEPS_DEG: [f64; 7] = [0.0, 30.0, 60.0, 90.0, -30.0, -60.0, -90.0];

impl Default for BikeWheelRig {
    fn default() -> Self {
        BikeWheelRig::new(Hpr::from_deg(33.3843, -0.2792, 2.4506), 5.0, 2.0)
    }
}

impl BikeWheelRig {
    /// A wheel with the given start attitude, hold and move times.
    pub fn new(start: Hpr, hold_s: f64, move_s: f64) -> BikeWheelRig {
        let mut rig = BikeWheelRig {
            start,
            hold_s,
            move_s,
            radius: 0.25,
            hub: Vec3::new(0.0, 0.0, 1.0),
            steps: [RigStep::default(); 7],
        };
        let step = hold_s + move_s;
        for (i, d) in TABLE_5_1_PITCH_STEPS_DEG.iter().enumerate() {
            let start_s = i as f64 * step;
            let mid = start_s + 0.5 * hold_s;
            let board = rig.default_mount(0).board_state(&rig.body(0, mid));
            rig.steps[i] = RigStep {
                start_s,
                end_s: start_s + hold_s,
                delta_heading_deg: 0.0,
                delta_pitch_deg: *d,
                expected: [board.rotation.to_hpr(), Hpr::default()],
            };
        }
        rig
    }
    /// The holds, in order.
    pub fn steps(&self) -> &[RigStep] {
        &self.steps
    }
    fn pitch(&self, t: f64) -> Ang {
        let keys = hold_keys(TABLE_5_1_PITCH_STEPS_DEG, self.hold_s + self.move_s);
        Ang::keyframes(t, &keys, self.move_s).deg()
    }
}

impl Motion for BikeWheelRig {
    fn body_count(&self) -> usize {
        1
    }
    fn body(&self, _body: usize, t: f64) -> BodyState {
        let p = self.pitch(t).plus(Ang::constant(self.start.pitch));
        BodyState::at_rest(Mat3::IDENTITY, self.hub)
            .then_axis(
                Vec3::Z,
                Ang::constant(core::f64::consts::FRAC_PI_2 - self.start.heading),
            )
            .then_axis(Vec3::Y, p.scale(-1.0))
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount {
            rotation: Mat3::rot_x(self.start.roll),
            offset: Vec3::new(0.0, 0.0, self.radius),
        }
    }
    fn duration(&self) -> f64 {
        7.0 * (self.hold_s + self.move_s) - self.move_s
    }
}

/// Thesis sec. 5.1.2, Table 5.2: two boards hinged like a joint. Body 0, the upper-limb board,
/// lies on a wooden block that turns in heading by 0/10/20/30/45°; body 1, the lower-limb
/// board, sits on a bike wheel carried by the block and pitches by 0/30/60/90° about the
/// wheel's horizontal axle. 20 holds: every heading change × every pitch change, in the table's
/// row order.
///
/// Start attitudes default to the table's first row (upper 14.10°, −4.06°, −1.39°; lower
/// 179.91°, 12.29°, 175.71°: the lower board is mounted upside down, so a +90° wheel turn takes
/// it over the top to pitch ≈ 78° with heading and roll flipped, as the table's last column
/// shows). The thesis' heading readings *fell* as the block turned, so
/// [`HingedJointRig::heading_direction`] defaults to −1 (counter-clockwise seen from above).
#[derive(Debug, Clone, PartialEq)]
pub struct HingedJointRig {
    /// Upper-limb board start attitude.
    pub upper_start: Hpr,
    /// Lower-limb board start attitude.
    pub lower_start: Hpr,
    /// +1: heading increases with the table's Δheading; −1 (default): decreases.
    pub heading_direction: f64,
    /// Hold per step, s (default 5).
    pub hold_s: f64,
    /// Move between steps, s (default 2).
    pub move_s: f64,
    steps: [RigStep; 20],
}

/// Table 5.2's heading changes of the upper board, degrees.
pub const TABLE_5_2_HEADING_STEPS_DEG: [f64; 5] = [0.0, 10.0, 20.0, 30.0, 45.0];
/// Table 5.2's pitch changes of the lower board, degrees.
pub const TABLE_5_2_PITCH_STEPS_DEG: [f64; 4] = [0.0, 30.0, 60.0, 90.0];

impl Default for HingedJointRig {
    fn default() -> Self {
        HingedJointRig::new(
            Hpr::from_deg(14.0964, -4.0617, -1.387),
            Hpr::from_deg(179.9064, 12.2932, 175.7148),
            5.0,
            2.0,
        )
    }
}

impl HingedJointRig {
    /// A rig with the given start attitudes, hold and move times.
    pub fn new(upper_start: Hpr, lower_start: Hpr, hold_s: f64, move_s: f64) -> HingedJointRig {
        let mut rig = HingedJointRig {
            upper_start,
            lower_start,
            heading_direction: -1.0,
            hold_s,
            move_s,
            steps: [RigStep::default(); 20],
        };
        rig.fill_steps();
        rig
    }
    fn fill_steps(&mut self) {
        let step = self.hold_s + self.move_s;
        for i in 0..20 {
            let start_s = i as f64 * step;
            let mid = start_s + 0.5 * self.hold_s;
            let e0 = self.body(0, mid).rotation.to_hpr();
            let e1 = self.body(1, mid).rotation.to_hpr();
            self.steps[i] = RigStep {
                start_s,
                end_s: start_s + self.hold_s,
                delta_heading_deg: TABLE_5_2_HEADING_STEPS_DEG[i / 4],
                delta_pitch_deg: TABLE_5_2_PITCH_STEPS_DEG[i % 4],
                expected: [e0, e1],
            };
        }
    }
    /// The same rig turning the other way (`direction` +1 or −1).
    pub fn with_heading_direction(mut self, direction: f64) -> HingedJointRig {
        self.heading_direction = if direction < 0.0 { -1.0 } else { 1.0 };
        self.fill_steps();
        self
    }
    /// The holds, in order.
    pub fn steps(&self) -> &[RigStep] {
        &self.steps
    }
    fn signals(&self, t: f64) -> (Ang, Ang) {
        let step = self.hold_s + self.move_s;
        let mut hk = [(0.0, 0.0); 20];
        let mut pk = [(0.0, 0.0); 20];
        for i in 0..20 {
            hk[i] = (i as f64 * step, TABLE_5_2_HEADING_STEPS_DEG[i / 4]);
            pk[i] = (i as f64 * step, TABLE_5_2_PITCH_STEPS_DEG[i % 4]);
        }
        (
            Ang::keyframes(t, &hk, self.move_s).deg(),
            Ang::keyframes(t, &pk, self.move_s).deg(),
        )
    }
}

impl Motion for HingedJointRig {
    fn body_count(&self) -> usize {
        2
    }
    fn body(&self, body: usize, t: f64) -> BodyState {
        let (dh, dp) = self.signals(t);
        // Rz(+θ) turns counter-clockwise seen from above, i.e. lowers the heading.
        let block = BodyState::at_rest(Mat3::IDENTITY, Vec3::new(0.0, 0.0, 0.8))
            .then_axis(Vec3::Z, dh.scale(-self.heading_direction));
        if body == 0 {
            return block.then_const(&Mat3::from_hpr(
                self.upper_start.heading,
                self.upper_start.pitch,
                self.upper_start.roll,
            ));
        }
        let lower0 = Mat3::from_hpr(
            self.lower_start.heading,
            self.lower_start.pitch,
            self.lower_start.roll,
        );
        // The wheel's axle is horizontal and square to the board's heading, oriented so that a
        // positive turn raises the board's x axis: a = u × ẑ for the horizontal heading u.
        let x = lower0.col(0);
        let u = Vec3::new(x.x, x.y, 0.0).normalized();
        let axle = u.cross(Vec3::Z).normalized();
        block
            .at_offset(Vec3::new(0.0, 0.35, -0.1))
            .then_axis(axle, dp)
            .then_const(&lower0)
    }
    fn default_mount(&self, body: usize) -> Mount {
        if body == 0 {
            Mount::default()
        } else {
            // On a spoke, 0.25 m from the hub.
            Mount::at(Vec3::new(0.25, 0.0, 0.0))
        }
    }
    fn duration(&self) -> f64 {
        20.0 * (self.hold_s + self.move_s) - self.move_s
    }
}

/// Which of the thesis' yardstick tests (sec. 5.2) to script.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YardstickTest {
    /// Sec. 5.2.2: 15 s, pitch from level up to 70° and back, heading fixed.
    PitchSweep,
    /// Sec. 5.2.3: 60 s, level, repeated heading sweeps of ±40° (6 s period).
    HeadingSweeps,
    /// Sec. 5.2.4: 15 s, a 60° heading turn, then a 60° pitch up.
    HeadingThenPitch,
}

/// A board on a hand-held yardstick (thesis sec. 5.2), pivoting about the hand.
/// Body 0 is the stick (origin at the hand); the board is [`Yardstick::radius`] along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Yardstick {
    /// Which test.
    pub test: YardstickTest,
    /// Heading the stick starts at (facing the optical system's x axis), rad. Default 90° (east).
    pub heading0: f64,
    /// Hand to board, m (default 0.3; the markers were about a foot apart, sec. 5.2.1).
    pub radius: f64,
}

impl Yardstick {
    /// A yardstick test with the defaults.
    pub fn new(test: YardstickTest) -> Yardstick {
        Yardstick {
            test,
            heading0: 90.0 * DEG,
            radius: 0.3,
        }
    }
    /// Heading and pitch signals (rad).
    pub fn heading_pitch(&self, t: f64) -> (Ang, Ang) {
        let inf = f64::INFINITY;
        match self.test {
            YardstickTest::PitchSweep => (
                Ang::constant(self.heading0),
                Ang::keyframes(
                    t,
                    &[
                        (0.0, 0.0),
                        (2.0, 0.0),
                        (7.0, 70.0),
                        (8.0, 70.0),
                        (13.0, 0.0),
                    ],
                    inf,
                )
                .deg(),
            ),
            YardstickTest::HeadingSweeps => {
                let env = Ang::min_jerk(t, 1.0, 3.0, 0.0, 1.0)
                    .plus(Ang::min_jerk(t, 57.0, 59.0, 0.0, -1.0));
                let sweep = Ang::sine(t - 3.0, 40.0 * DEG, 1.0 / 6.0, 0.0, 0.0);
                (
                    sweep.times(env).plus(Ang::constant(self.heading0)),
                    Ang::default(),
                )
            }
            YardstickTest::HeadingThenPitch => (
                Ang::keyframes(t, &[(0.0, 0.0), (2.0, 0.0), (6.0, 60.0)], inf)
                    .deg()
                    .plus(Ang::constant(self.heading0)),
                Ang::keyframes(t, &[(0.0, 0.0), (8.0, 0.0), (12.0, 60.0)], inf).deg(),
            ),
        }
    }
}

impl Motion for Yardstick {
    fn body_count(&self) -> usize {
        1
    }
    fn body(&self, _body: usize, t: f64) -> BodyState {
        let (h, p) = self.heading_pitch(t);
        BodyState::at_rest(Mat3::IDENTITY, Vec3::new(0.0, 0.0, 1.2))
            .then_axis(
                Vec3::Z,
                h.scale(-1.0)
                    .plus(Ang::constant(core::f64::consts::FRAC_PI_2)),
            )
            .then_axis(Vec3::Y, p.scale(-1.0))
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount::at(Vec3::new(self.radius, 0.0, 0.0))
    }
    fn duration(&self) -> f64 {
        match self.test {
            YardstickTest::HeadingSweeps => 60.0,
            _ => 15.0,
        }
    }
}

/// A board swung about a horizontal axis through a full turn and back: level → straight up
/// (pitch +90°) → over the top, upside down → straight down (−90°) → level, then the reverse.
/// Body 0 is the arm (origin at the pivot); the board is 0.35 m out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverTheTop {
    /// Heading of the swing plane, rad (default 0, north).
    pub heading: f64,
}

impl Default for OverTheTop {
    fn default() -> Self {
        OverTheTop { heading: 0.0 }
    }
}

impl OverTheTop {
    /// The rotation angle about the axle (rad): held at 0 for 1 s, 0 → 360° over 1–6 s, held
    /// 6–8 s, back to 0 over 8–13 s, held to the end.
    pub fn swing(&self, t: f64) -> Ang {
        Ang::keyframes(
            t,
            &[
                (0.0, 0.0),
                (1.0, 0.0),
                (6.0, 360.0),
                (8.0, 360.0),
                (13.0, 0.0),
            ],
            f64::INFINITY,
        )
        .deg()
    }
}

impl Motion for OverTheTop {
    fn body_count(&self) -> usize {
        1
    }
    fn body(&self, _body: usize, t: f64) -> BodyState {
        BodyState::at_rest(Mat3::IDENTITY, Vec3::new(0.0, 0.0, 1.4))
            .then_axis(
                Vec3::Z,
                Ang::constant(core::f64::consts::FRAC_PI_2 - self.heading),
            )
            .then_axis(Vec3::Y, self.swing(t).scale(-1.0))
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount::at(Vec3::new(0.35, 0.0, 0.0))
    }
    fn duration(&self) -> f64 {
        14.0
    }
}

/// `Motion` for a nine-segment motion of a [`Skeleton`] that has `skeleton` and `pose(t)`:
/// segment `body` of the pose at `t` clamped to the motion, boards mounted as the skeleton's
/// defaults. The duration is the `duration_s` field, or `|m| expression`.
macro_rules! skeletal_motion {
    ($t:ty) => {
        $crate::motions::skeletal_motion!($t, |m| m.duration_s);
    };
    ($t:ty, |$m:pat_param| $duration:expr) => {
        impl $crate::truth::Motion for $t {
            fn body_count(&self) -> usize {
                9
            }
            fn body(&self, body: usize, t: f64) -> $crate::truth::BodyState {
                use $crate::skeleton::Segment;
                let seg = Segment::from_index(body).unwrap_or(Segment::Torso);
                let t = t.clamp(0.0, $crate::truth::Motion::duration(self));
                self.skeleton.segment(&self.pose(t), seg)
            }
            fn default_mount(&self, body: usize) -> $crate::truth::Mount {
                use $crate::skeleton::Segment;
                self.skeleton
                    .default_mount(Segment::from_index(body).unwrap_or(Segment::Torso))
            }
            fn duration(&self) -> f64 {
                let $m = self;
                $duration
            }
        }
    };
}
pub(crate) use skeletal_motion;

/// Standing still: arms hanging slightly away from the body, elbows a little bent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StillPose {
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Facing, clockwise from north, rad (default 30°).
    pub heading: f64,
    /// Script length, s (default 60).
    pub duration_s: f64,
}

impl Default for StillPose {
    fn default() -> Self {
        StillPose {
            skeleton: Skeleton::default(),
            heading: 30.0 * DEG,
            duration_s: 60.0,
        }
    }
}

impl StillPose {
    /// The pose (constant).
    pub fn pose(&self, _t: f64) -> Pose {
        let mut p = self.skeleton.standing(self.heading);
        let arm = LimbPose {
            abduction: Ang::constant(8.0 * DEG),
            distal_flexion: Ang::constant(10.0 * DEG),
            ..LimbPose::default()
        };
        p.left_arm = arm;
        p.right_arm = arm;
        p
    }
}
skeletal_motion!(StillPose);

/// A natural 64 s whole-body sequence: stand (0–3 s), walk north at 1.2 m/s with arm swing and
/// pelvis bounce (3–33 s, 0.9 Hz stride), stand, both arms raised forward to 90° and back
/// (36–42 s), sideways to 90° and back (42–48 s), a squat with arms forward (48–55 s: hips 95°,
/// knees 110°, torso 35°, feet kept planted), stand to the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullBodySequence {
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Script length, s (64).
    pub duration_s: f64,
}

impl Default for FullBodySequence {
    fn default() -> Self {
        FullBodySequence {
            skeleton: Skeleton::default(),
            duration_s: 64.0,
        }
    }
}

impl FullBodySequence {
    /// Walking speed, m/s.
    pub const WALK_SPEED: f64 = 1.2;
    /// Stride frequency, Hz.
    pub const STRIDE_HZ: f64 = 0.9;

    /// The pose at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let sk = &self.skeleton;
        let mut p = sk.standing(0.0);
        let f = Self::STRIDE_HZ;
        let pi = core::f64::consts::PI;
        // Walking envelope: 0 → 1 over 3–5 s, 1 → 0 over 31–33 s.
        let e = Ang::min_jerk(t, 3.0, 5.0, 0.0, 1.0).plus(Ang::min_jerk(t, 31.0, 33.0, 0.0, -1.0));
        let dist = Ang::ramp_integral(t, 3.0, 5.0, Self::WALK_SPEED).plus(Ang::ramp_integral(
            t,
            31.0,
            33.0,
            -Self::WALK_SPEED,
        ));
        let gait = |amp: f64, phase: f64, offset: f64| Ang::sine(t, amp, f, phase, offset).times(e);
        p.left_leg.flexion = gait(0.35, 0.0, 0.05);
        p.right_leg.flexion = gait(0.35, pi, 0.05);
        p.left_leg.distal_flexion = gait(0.3, -0.5 * pi, 0.35);
        p.right_leg.distal_flexion = gait(0.3, 0.5 * pi, 0.35);
        p.left_arm.flexion = gait(0.3, pi, 0.0);
        p.right_arm.flexion = gait(0.3, 0.0, 0.0);
        p.left_arm.distal_flexion = gait(0.15, pi, 0.3);
        p.right_arm.distal_flexion = gait(0.15, 0.0, 0.3);
        p.twist = gait(0.08, 0.0, 0.0);
        p.lean = e.scale(0.05);
        let bounce = Ang::sine(t, 0.015, 2.0 * f, 0.5 * pi, -0.015).times(e);

        // Arm raises: forward, then sideways.
        let inf = f64::INFINITY;
        let fwd = Ang::keyframes(
            t,
            &[
                (0.0, 0.0),
                (36.0, 0.0),
                (38.5, 90.0),
                (39.5, 90.0),
                (42.0, 0.0),
            ],
            inf,
        )
        .deg();
        let side = Ang::keyframes(
            t,
            &[
                (0.0, 0.0),
                (42.0, 0.0),
                (44.5, 90.0),
                (45.5, 90.0),
                (48.0, 0.0),
            ],
            inf,
        )
        .deg();
        // Squat.
        let squat = |v: f64| {
            Ang::keyframes(
                t,
                &[(0.0, 0.0), (48.0, 0.0), (51.0, v), (52.0, v), (55.0, 0.0)],
                inf,
            )
            .deg()
        };
        let (hip, knee, lean, arms) = (squat(95.0), squat(110.0), squat(35.0), squat(60.0));
        for arm in [&mut p.left_arm, &mut p.right_arm] {
            arm.flexion = arm.flexion.plus(fwd).plus(arms);
            arm.abduction = side.plus(Ang::constant(5.0 * DEG));
        }
        for leg in [&mut p.left_leg, &mut p.right_leg] {
            leg.flexion = leg.flexion.plus(hip);
            leg.distal_flexion = leg.distal_flexion.plus(knee);
        }
        p.lean = p.lean.plus(lean);
        // Feet planted in the squat: thigh at (hip − lean) forward of the downward vertical, shin
        // at (hip − lean − knee); the pelvis sits where those legs put it.
        let th = hip.plus(lean.scale(-1.0));
        let sh = th.plus(knee.scale(-1.0));
        let (lt, ls) = (sk.thigh_length, sk.shin_length);
        let squat_z = th
            .cos()
            .scale(lt)
            .plus(sh.cos().scale(ls))
            .plus(Ang::constant(-(lt + ls)));
        let squat_y = th.sin().scale(-lt).plus(sh.sin().scale(-ls));
        p.root[1] = dist.plus(squat_y);
        p.root[2] = Ang::constant(sk.pelvis_height).plus(bounce).plus(squat_z);
        p
    }
}
skeletal_motion!(FullBodySequence);

/// A 12 s fast sequence: right-arm throws (1–5 s, 1.5 Hz, peak segment rates ≈ 430–860 °/s),
/// torso twists with left-arm swings (5–9 s), right-leg kicks (9–12 s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastSequence {
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Script length, s (12).
    pub duration_s: f64,
}

impl Default for FastSequence {
    fn default() -> Self {
        FastSequence {
            skeleton: Skeleton::default(),
            duration_s: 12.0,
        }
    }
}

impl FastSequence {
    /// The pose at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let mut p = self.skeleton.standing(45.0 * DEG);
        let window = |a: f64, b: f64| {
            Ang::min_jerk(t, a, a + 0.5, 0.0, 1.0).plus(Ang::min_jerk(t, b - 0.5, b, 0.0, -1.0))
        };
        let half_pi = 0.5 * core::f64::consts::PI;
        let (e1, e2, e3) = (window(1.0, 5.0), window(5.0, 9.0), window(9.0, 12.0));
        p.right_arm.flexion = Ang::sine(t, 0.8, 1.5, 0.0, 0.8).times(e1);
        p.right_arm.distal_flexion = Ang::sine(t, 0.8, 1.5, half_pi, 0.9).times(e1);
        p.twist = Ang::sine(t, 35.0 * DEG, 1.2, 0.0, 0.0).times(e2);
        p.left_arm.abduction = Ang::sine(t, 0.7, 1.8, 0.0, 0.7).times(e2);
        p.right_leg.flexion = Ang::sine(t, 0.6, 1.5, 0.0, 0.6).times(e3);
        p.right_leg.distal_flexion = Ang::sine(t, 0.6, 1.5, -half_pi, 0.6).times(e3);
        p
    }
}
skeletal_motion!(FastSequence);
