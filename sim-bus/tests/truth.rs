//! Truth consistency: the scripted kinematics are exact derivatives of each other, and the
//! motions do what their docs say.

use sim_bus::math::Vec3;
use sim_bus::motions::{
    BikeWheelRig, FastSequence, FullBodySequence, HingedJointRig, OverTheTop, StillPose, Yardstick,
    YardstickTest, TABLE_5_1_PITCH_STEPS_DEG,
};
use sim_bus::skeleton::Segment;
use sim_bus::truth::{BodyState, MagneticEnvironment, Motion, STANDARD_GRAVITY};

mod support;
use support::{board, integrate};

#[test]
fn integrated_angular_velocity_reproduces_orientation_over_60_s() {
    let m = FullBodySequence::default();
    assert!(m.duration() >= 60.0);
    for seg in Segment::ALL {
        let b = seg.index();
        let q = integrate(&m, b, 0.0, 60.0, 2e-3);
        let err = q.angle_to(board(&m, b, 60.0).quat()).to_degrees();
        println!("{seg:?}: {err:.2e}°");
        assert!(err < 0.01, "{seg:?}: {err}° after 60 s");
    }
    // The rigs and the fast sequence too (shorter scripts, faster rates).
    let fast = FastSequence::default();
    for b in [2usize, 3, 4, 7, 8] {
        let err = integrate(&fast, b, 0.0, 12.0, 1e-3)
            .angle_to(board(&fast, b, 12.0).quat())
            .to_degrees();
        assert!(err < 0.01, "fast body {b}: {err}°");
    }
    let over = OverTheTop::default();
    let err = integrate(&over, 0, 0.0, 7.0, 1e-3)
        .angle_to(board(&over, 0, 7.0).quat())
        .to_degrees();
    assert!(err < 0.01, "over the top: {err}°");
    let joint = HingedJointRig::default();
    let err = integrate(&joint, 1, 0.0, 60.0, 1e-3)
        .angle_to(board(&joint, 1, 60.0).quat())
        .to_degrees();
    assert!(err < 0.01, "hinged joint lower board: {err}°");
}

#[test]
fn twice_differentiated_positions_reproduce_linear_acceleration() {
    let h = 2.5e-4;
    let check = |m: &dyn Fn(f64) -> BodyState, t: f64, what: &str| {
        let (p0, p1, p2) = (m(t - h).position, m(t).position, m(t + h).position);
        let acc = (p2 - p1 * 2.0 + p0) * (1.0 / (h * h));
        let vel = (p2 - p0) * (1.0 / (2.0 * h));
        let s = m(t);
        // Central differences at h = 0.25 ms are good to ~h²/12 · (4th derivative), relative
        // 1e-5 even for the fast sequence's 50 m/s²; at the C² junctions between scripted
        // moves (jerk steps) the error is O(h · jerk), about 1e-4 m/s².
        let tol_a = 5e-4 * (1.0 + s.acceleration.norm());
        let tol_v = 1e-5 * (1.0 + s.velocity.norm());
        assert!(
            (acc - s.acceleration).norm() < tol_a,
            "{what} t={t}: fd accel {acc:?} vs {:?}",
            s.acceleration
        );
        assert!(
            (vel - s.velocity).norm() < tol_v,
            "{what} t={t}: fd vel {vel:?} vs {:?}",
            s.velocity
        );
    };
    let full = FullBodySequence::default();
    let fast = FastSequence::default();
    let mut max_acc: f64 = 0.0;
    for seg in Segment::ALL {
        let b = seg.index();
        for k in 0..640 {
            let t = 0.05 + k as f64 * 0.1;
            check(&|t| board(&full, b, t), t, "full body");
            max_acc = max_acc.max(board(&full, b, t).acceleration.norm());
        }
        for k in 0..119 {
            check(&|t| board(&fast, b, t), 0.05 + k as f64 * 0.1, "fast");
        }
    }
    // The kinematic chain gives real (non-zero) linear acceleration.
    assert!(max_acc > 2.0, "max board acceleration {max_acc} m/s²");
    for k in 0..60 {
        let t = 0.3 + k as f64 * 0.23;
        let bw = BikeWheelRig::default();
        check(&|t| board(&bw, 0, t), t, "bike wheel");
        let j = HingedJointRig::default();
        check(&|t| board(&j, 1, t), t * 10.0, "joint");
        let y = Yardstick::new(YardstickTest::HeadingSweeps);
        check(&|t| board(&y, 0, t), t * 4.0, "yardstick");
        check(&|t| board(&OverTheTop::default(), 0, t), t, "over the top");
    }
}

#[test]
fn still_pose_is_still_and_reads_gravity_and_the_field() {
    let m = StillPose::default();
    let env = MagneticEnvironment::default();
    for seg in Segment::ALL {
        let s = board(&m, seg.index(), 12.3);
        assert!(s.omega.norm() < 1e-12 && s.acceleration.norm() < 1e-12);
        assert!((s.specific_force_body().norm() - STANDARD_GRAVITY).abs() < 1e-9);
        let b = sim_bus::truth::BoardInputs::from_state(&s, &env);
        assert!((b.field.norm() - 50.0).abs() < 1e-9);
    }
    // Torso board upright: x up, so specific force along +x.
    let torso = board(&m, 0, 0.0).specific_force_body();
    assert!((torso.x - STANDARD_GRAVITY).abs() < 1e-9);
    // The earth's field: 50 µT, 65° down, towards magnetic north (frames.md).
    let e = env.earth();
    assert!(
        e.x.abs() < 1e-12 && (e.y - 50.0 * 65f64.to_radians().cos()).abs() < 1e-9 && e.z < -45.0
    );
}

#[test]
fn fast_sequence_peaks_above_300_dps() {
    let m = FastSequence::default();
    let mut peak: f64 = 0.0;
    for seg in Segment::ALL {
        for k in 0..12_000 {
            peak = peak.max(
                board(&m, seg.index(), k as f64 * 1e-3)
                    .omega
                    .norm()
                    .to_degrees(),
            );
        }
    }
    println!("fast sequence peak segment rate: {peak:.0} °/s");
    assert!(peak >= 300.0, "peak {peak} °/s");
    assert!(peak < 2000.0, "peak {peak} °/s is beyond human motion");
}

#[test]
fn full_body_sequence_walks_raises_arms_and_squats() {
    let m = FullBodySequence::default();
    let pelvis = |t: f64| m.body(0, t).position;
    // Walks about 30 m north.
    let walked = pelvis(34.0).y - pelvis(2.0).y;
    assert!((walked - 1.2 * 28.0).abs() < 1.0, "walked {walked} m");
    // Arms raised forward to horizontal at 39 s: upper-arm x points north, level.
    let arm = board(&m, Segment::LeftUpperArm.index(), 39.0)
        .rotation
        .to_hpr();
    assert!(
        arm.pitch.abs().to_degrees() < 1.0
            && arm
                .heading
                .to_degrees()
                .min(360.0 - arm.heading.to_degrees())
                < 1.0,
        "{arm:?}"
    );
    // Squat bottom at 51.5 s: pelvis about 0.37 m lower, shins still reach the floor.
    let drop = pelvis(47.0).z - pelvis(51.5).z;
    assert!((0.3..0.45).contains(&drop), "squat drop {drop} m");
    let shin = m.body(Segment::LeftShin.index(), 51.5);
    let ankle = shin
        .at_offset(Vec3::new(m.skeleton.shin_length, 0.0, 0.0))
        .position;
    assert!((ankle.z - 0.08).abs() < 0.01, "ankle height {}", ankle.z);
}

#[test]
fn over_the_top_passes_both_vertical_poles() {
    let m = OverTheTop::default();
    let (mut lo, mut hi): (f64, f64) = (0.0, 0.0);
    for k in 0..14_000 {
        let p = board(&m, 0, k as f64 * 1e-3)
            .rotation
            .to_hpr()
            .pitch
            .to_degrees();
        lo = lo.min(p);
        hi = hi.max(p);
    }
    assert!(hi > 89.9 && lo < -89.9, "{lo}..{hi}");
    // Upside down at the top of the swing's second half: heading flipped, roll 180°.
    let top = board(&m, 0, 3.5).rotation.to_hpr();
    assert!(
        (top.heading.to_degrees() - 180.0).abs() < 1e-6
            && (top.roll.to_degrees().abs() - 180.0).abs() < 1e-6
    );
}

#[test]
fn bike_wheel_steps_match_table_5_1() {
    let rig = BikeWheelRig::default();
    assert_eq!(rig.steps().len(), 7);
    for (s, d) in rig.steps().iter().zip(TABLE_5_1_PITCH_STEPS_DEG) {
        assert_eq!(s.delta_pitch_deg, d);
        let e = s.expected[0];
        // −0.28° − 90° is just past straight down: the board goes over, pitch −89.72°.
        let p = (-0.2792 + d).to_radians().sin().asin().to_degrees();
        assert!((e.pitch.to_degrees() - p).abs() < 1e-9, "{d}: {e:?}");
        if d > -90.0 {
            assert!(
                (e.heading.to_degrees() - 33.3843).abs() < 1e-9
                    && (e.roll.to_degrees() - 2.4506).abs() < 1e-9
            );
        }
        // Still throughout the hold.
        for k in 0..=10 {
            let t = s.start_s + (s.end_s - s.start_s) * k as f64 / 10.0;
            let b = board(&rig, 0, t);
            assert!(b.omega.norm() < 1e-12 && b.acceleration.norm() < 1e-12);
            assert!(b.rotation.to_hpr().pitch.to_degrees() - e.pitch.to_degrees() < 1e-9);
        }
    }
    assert!((rig.duration() - rig.steps()[6].end_s).abs() < 1e-9);
}

#[test]
fn hinged_joint_steps_match_table_5_2() {
    let rig = HingedJointRig::default();
    assert_eq!(rig.steps().len(), 20);
    let s0 = rig.steps()[0];
    for s in rig.steps() {
        let (up, lo) = (s.expected[0], s.expected[1]);
        // Upper board: heading falls by Δheading, pitch and roll unchanged.
        let dh = (s0.expected[0].heading - up.heading)
            .to_degrees()
            .rem_euclid(360.0);
        assert!((dh - s.delta_heading_deg).abs() < 1e-6, "{s:?}");
        assert!((up.pitch - s0.expected[0].pitch).abs() < 1e-9);
        // Lower board: the wheel pitches it by Δpitch (its x axis rises), carried by the block.
        let x0 = s0.expected[1].limb_vector();
        let x = lo.limb_vector();
        let rise = x.z.asin() - x0.z.asin();
        if s.delta_pitch_deg < 90.0 {
            assert!(
                (rise.to_degrees() - s.delta_pitch_deg).abs() < 1e-6,
                "{s:?}"
            );
        } else {
            // 12.3° + 90° goes over the top: pitch 77.7°, heading turned half way round.
            assert!(
                (lo.pitch.to_degrees() - (180.0 - 12.2932 - 90.0)).abs() < 1e-6,
                "{lo:?}"
            );
        }
        let b = board(&rig, 1, 0.5 * (s.start_s + s.end_s));
        assert!(b.omega.norm() < 1e-12);
    }
}

#[test]
fn yardstick_tests_have_the_thesis_shapes() {
    let p = Yardstick::new(YardstickTest::PitchSweep);
    assert_eq!(p.duration(), 15.0);
    assert!((board(&p, 0, 7.5).rotation.to_hpr().pitch.to_degrees() - 70.0).abs() < 1e-9);
    assert!(board(&p, 0, 14.0).rotation.to_hpr().pitch.abs() < 1e-12);
    let h = Yardstick::new(YardstickTest::HeadingSweeps);
    assert_eq!(h.duration(), 60.0);
    let mut lo: f64 = 360.0;
    let mut hi: f64 = 0.0;
    let mut crossings = 0;
    let mut prev = 90.0;
    for k in 0..6000 {
        let hd = board(&h, 0, k as f64 * 0.01)
            .rotation
            .to_hpr()
            .heading
            .to_degrees();
        lo = lo.min(hd);
        hi = hi.max(hd);
        if (prev - 90.0) * (hd - 90.0) < 0.0 {
            crossings += 1;
        }
        prev = hd;
        assert!(board(&h, 0, k as f64 * 0.01).rotation.to_hpr().pitch.abs() < 1e-12);
    }
    assert!(lo < 52.0 && hi > 128.0, "{lo}..{hi}");
    assert!(crossings >= 16, "repeated sweeps: {crossings} crossings");
    let hp = Yardstick::new(YardstickTest::HeadingThenPitch);
    let end = board(&hp, 0, 14.0).rotation.to_hpr();
    assert!(
        (end.heading.to_degrees() - 150.0).abs() < 1e-9
            && (end.pitch.to_degrees() - 60.0).abs() < 1e-9
    );
}
