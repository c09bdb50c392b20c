//! Sensor-to-segment alignment: each board's rotation to its segment (`board_to_segment`,
//! board axes → segment axes, as `SensorPlacement` carries it) from calibration poses and
//! movements of the wearer, the way Xsens MVN and OpenSense calibrate a garment on its wearer.
//!
//! - **N-pose** (standing straight, arms hanging): gravity in each board's frame is its
//!   segment's long axis (x: up for the torso, down for the limbs). The rotation about that axis
//!   comes from the torso's facing: the torso board is taken to face forward (its z, made
//!   horizontal), and each limb segment faces the same way, found in its board's frame through
//!   the filter's orientations — so it carries the filter's heading errors between boards.
//! - **T-pose** (arms straight out sideways): gravity is then the arm segments' y axis (the
//!   left arm's y points up, the right's down), which fixes the arms' rotation without headings.
//! - **Functional step**: a hinge's axis in both boards' frames from their gyros alone, by
//!   T. Seel, J. Raisch and T. Schauer's joint-axis identification ("IMU-based joint angle
//!   measurement for gait analysis", *Sensors* 14, 2014): for a hinge with unit axis j₁ in
//!   board 1 and j₂ in board 2, |ω₁ × j₁| = |ω₂ × j₂| at every instant; the axes minimise the
//!   squared differences (Gauss–Newton over spherical coordinates, our implementation). The
//!   knee's axis is the thigh's and shin's y, the elbow's the upper arm's and forearm's; a bow
//!   (the torso bending forward about its own y) gives the torso's y as the principal axis of
//!   its gyro's rates.

use nalgebra::{Matrix3, Matrix4, Rotation3, UnitQuaternion, Vector3, Vector4};

use super::Segment;

/// Why an alignment could not be found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AlignmentError {
    /// A gravity or axis direction was zero or not finite (segment index).
    Degenerate(usize),
    /// Too few moving samples for an axis fit (have, need).
    TooFewSamples(usize, usize),
}

impl core::fmt::Display for AlignmentError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            AlignmentError::Degenerate(s) => write!(
                f,
                "segment {s}: its gravity or axis direction is zero or not finite (was the board still and reporting?)"
            ),
            AlignmentError::TooFewSamples(have, need) => write!(
                f,
                "only {have} samples with the joint moving, need at least {need}"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for AlignmentError {}

fn unit(v: Vector3<f32>, seg: usize) -> Result<Vector3<f32>, AlignmentError> {
    let n = v.norm();
    if n.is_finite() && n > 1e-6 {
        Ok(v / n)
    } else {
        Err(AlignmentError::Degenerate(seg))
    }
}

/// `board_to_segment` from the segment's x axis and an approximate y axis, both in board
/// axes (y is made orthogonal to x).
pub fn from_axes(
    x: Vector3<f32>,
    y_approx: Vector3<f32>,
    seg: usize,
) -> Result<UnitQuaternion<f32>, AlignmentError> {
    let x = unit(x, seg)?;
    let y = unit(y_approx - x * x.dot(&y_approx), seg)?;
    let z = x.cross(&y);
    // Columns: segment axes in board coordinates (segment → board); its transpose maps board
    // axes to segment axes.
    let m = Matrix3::from_columns(&[x, y, z]);
    Ok(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(m.transpose()),
    ))
}

/// The segment axes in board coordinates (columns x, y, z) of a `board_to_segment`.
pub fn segment_axes(board_to_segment: &UnitQuaternion<f32>) -> Matrix3<f32> {
    board_to_segment.inverse().to_rotation_matrix().into_inner()
}

/// The segment's orientation (segment → ENU) of a board orientation (board → ENU) and the
/// board's `board_to_segment`: the board's rotation with its mounting undone. The one place the
/// tracker, the headings, export and plot take a board to its segment.
pub fn segment_orientation(
    board: &UnitQuaternion<f32>,
    board_to_segment: &UnitQuaternion<f32>,
) -> UnitQuaternion<f32> {
    board * board_to_segment.inverse()
}

/// One board over a still pose: the inputs [`npose`] and [`tpose_arms`] take from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StillPose {
    /// The sum of its up directions (ENU z in board axes) over the pose.
    pub up: Vector3<f32>,
    /// Its middle orientation (board → ENU).
    pub middle: UnitQuaternion<f32>,
    /// The largest angle any orientation of the pose is from the middle one, radians (how
    /// still it was held).
    pub moved: f32,
}

/// The still pose of a board from its orientations over the pose, in time order; `None`
/// without any. The one stillness test of an orientation stretch (the N-pose re-take, the body
/// calibration's poses, the simulated calibration script): callers refuse a pose whose
/// `moved` exceeds their bound.
pub fn still_pose(boards: &[UnitQuaternion<f32>]) -> Option<StillPose> {
    let middle = *boards.get(boards.len() / 2)?;
    let mut up = Vector3::zeros();
    let mut moved = 0.0f32;
    for q in boards {
        up += q.inverse() * Vector3::z();
        moved = moved.max(q.angle_to(&middle));
    }
    Some(StillPose { up, middle, moved })
}

/// N-pose alignment (module docs). `up`: the mean specific force of each board over the still
/// pose, board axes (any scale); `boards`: the filter's board orientations then (board → ENU),
/// both indexed by [`Segment::index`].
pub fn npose(
    up: &[Vector3<f32>; 9],
    boards: &[UnitQuaternion<f32>; 9],
) -> Result<[UnitQuaternion<f32>; 9], AlignmentError> {
    let t = Segment::Torso.index();
    let torso_x = unit(up[t], t)?;
    let torso = from_axes(torso_x, Vector3::z().cross(&torso_x), t)?;
    // The torso's forward (segment z) in ENU, horizontal.
    let fwd_board = segment_axes(&torso).column(2).into_owned();
    let f = boards[t] * fwd_board;
    let forward = unit(Vector3::new(f.x, f.y, 0.0), t)?;
    let mut out = [torso; 9];
    for s in &Segment::ALL[1..] {
        let i = s.index();
        let x = -unit(up[i], i)?;
        // Limb y = z × x with z forward.
        let z = boards[i].inverse() * forward;
        out[i] = from_axes(x, z.cross(&x), i)?;
    }
    Ok(out)
}

/// T-pose refinement of the arms (module docs): `up` is each board's mean specific force in
/// the T-pose; the arm segments keep their N-pose x and take y from gravity.
pub fn tpose_arms(
    npose: &[UnitQuaternion<f32>; 9],
    up: &[Vector3<f32>; 9],
) -> Result<[UnitQuaternion<f32>; 9], AlignmentError> {
    let mut out = *npose;
    for (s, sign) in [
        (Segment::LeftUpperArm, 1.0),
        (Segment::LeftForearm, 1.0),
        (Segment::RightUpperArm, -1.0),
        (Segment::RightForearm, -1.0),
    ] {
        let i = s.index();
        let x = segment_axes(&npose[i]).column(0).into_owned();
        out[i] = from_axes(x, unit(up[i], i)? * sign, i)?;
    }
    Ok(out)
}

/// Take a segment's y axis (board axes) from a fitted axis, exactly, and its x from the current
/// x made orthogonal to it: the functional step's result (a hinge axis is sharper than the
/// N-pose's gravity, which also carries how far the limb hung from vertical). The axis' sign is
/// taken so that it is closer to the current y (an axis fit has no sign).
pub fn with_y_axis(
    current: &UnitQuaternion<f32>,
    axis: Vector3<f32>,
    seg: usize,
) -> Result<UnitQuaternion<f32>, AlignmentError> {
    let m = segment_axes(current);
    let (x, y) = (m.column(0).into_owned(), m.column(1).into_owned());
    let a = unit(axis, seg)?;
    let y = if a.dot(&y) < 0.0 { -a } else { a };
    let x = unit(x - y * y.dot(&x), seg)?;
    let z = x.cross(&y);
    let m = Matrix3::from_columns(&[x, y, z]);
    Ok(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(m.transpose()),
    ))
}

/// The principal axis of angular rates (board axes): the axis of a movement about one axis,
/// such as a bow. Sign arbitrary.
pub fn principal_axis(rates: &[Vector3<f32>]) -> Option<Vector3<f32>> {
    let mut m = Matrix3::zeros();
    for w in rates {
        if w.iter().all(|v| v.is_finite()) {
            m += w * w.transpose();
        }
    }
    let e = m.symmetric_eigen();
    let (mut best, mut val) = (0, f32::MIN);
    for (i, v) in e.eigenvalues.iter().enumerate() {
        if *v > val {
            best = i;
            val = *v;
        }
    }
    (val > 0.0).then(|| e.eigenvectors.column(best).into_owned())
}

/// Smallest rate a sample needs (rad/s, either board) to take part in an axis fit.
pub const MOVING_RAD_S: f32 = 0.2;
/// Fewest moving samples an axis fit accepts.
pub const MIN_AXIS_SAMPLES: usize = 50;

/// A rate pair moving enough and finite.
fn usable([a, b]: &[Vector3<f32>; 2]) -> bool {
    a.norm().max(b.norm()) > MOVING_RAD_S && a.iter().chain(b.iter()).all(|v| v.is_finite())
}

fn spherical(p: f32, t: f32) -> Vector3<f32> {
    Vector3::new(
        libm::cosf(p) * libm::cosf(t),
        libm::cosf(p) * libm::sinf(t),
        libm::sinf(p),
    )
}

fn angles_of(j: &Vector3<f32>) -> (f32, f32) {
    (libm::asinf(j.z.clamp(-1.0, 1.0)), libm::atan2f(j.y, j.x))
}

/// A hinge's axis in both boards' frames from pairs of gyro rates (board 1, board 2; rad/s),
/// starting from guesses `j1`, `j2` (Seel et al. 2014, module docs). Returns unit axes (sign
/// as the guesses) and the rms residual, rad/s.
pub fn hinge_axes(
    rates: &[[Vector3<f32>; 2]],
    j1: Vector3<f32>,
    j2: Vector3<f32>,
) -> Result<(Vector3<f32>, Vector3<f32>, f32), AlignmentError> {
    let moving = rates.iter().filter(|p| usable(p)).count();
    if moving < MIN_AXIS_SAMPLES {
        return Err(AlignmentError::TooFewSamples(moving, MIN_AXIS_SAMPLES));
    }
    let j1 = unit(j1, 0)?;
    let j2 = unit(j2, 0)?;
    let (p1, t1) = angles_of(&j1);
    let (p2, t2) = angles_of(&j2);
    // Parameters in f64: the normal equations square the Jacobian's condition (lib docs).
    let mut x = [p1 as f64, t1 as f64, p2 as f64, t2 as f64];
    let mut rms = 0.0f64;
    for _ in 0..40 {
        let mut jtj = Matrix4::<f64>::zeros();
        let mut jte = Vector4::<f64>::zeros();
        let mut sq = 0.0f64;
        let mut n = 0usize;
        let a1 = spherical(x[0] as f32, x[1] as f32).cast::<f64>();
        let a2 = spherical(x[2] as f32, x[3] as f32).cast::<f64>();
        // ∂j/∂p and ∂j/∂t.
        let dj = |p: f64, t: f64| {
            (
                Vector3::new(
                    -libm::sin(p) * libm::cos(t),
                    -libm::sin(p) * libm::sin(t),
                    libm::cos(p),
                ),
                Vector3::new(
                    -libm::cos(p) * libm::sin(t),
                    libm::cos(p) * libm::cos(t),
                    0.0,
                ),
            )
        };
        let (d1p, d1t) = dj(x[0], x[1]);
        let (d2p, d2t) = dj(x[2], x[3]);
        for [w1, w2] in rates {
            if !usable(&[*w1, *w2]) {
                continue;
            }
            let (w1, w2) = (w1.cast::<f64>(), w2.cast::<f64>());
            let (c1, c2) = (w1.cross(&a1).norm(), w2.cross(&a2).norm());
            if c1 < 1e-9 || c2 < 1e-9 {
                continue;
            }
            let e = c1 - c2;
            // ∂|w × j|/∂j = (|w|² j − (w·j) w) / |w × j|.
            let g1 = (a1 * w1.norm_squared() - w1 * w1.dot(&a1)) / c1;
            let g2 = (a2 * w2.norm_squared() - w2 * w2.dot(&a2)) / c2;
            let row = Vector4::new(g1.dot(&d1p), g1.dot(&d1t), -g2.dot(&d2p), -g2.dot(&d2t));
            jtj += row * row.transpose();
            jte += row * e;
            sq += e * e;
            n += 1;
        }
        rms = libm::sqrt(sq / n.max(1) as f64);
        // Levenberg damping keeps the step sane where the cost is flat.
        let damped = jtj + Matrix4::identity() * (1e-6 * jtj.trace().max(1e-12));
        let Some(step) = damped.cholesky().map(|c| c.solve(&jte)) else {
            break;
        };
        for k in 0..4 {
            x[k] -= step[k];
        }
        if step.norm() < 1e-9 {
            break;
        }
    }
    let mut a1 = spherical(x[0] as f32, x[1] as f32);
    let mut a2 = spherical(x[2] as f32, x[3] as f32);
    if a1.dot(&j1) < 0.0 {
        a1 = -a1;
    }
    if a2.dot(&j2) < 0.0 {
        a2 = -a2;
    }
    Ok((a1, a2, rms as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_still_pose_sums_the_up_directions_and_measures_how_far_it_moved() {
        let tilt = |deg: f32| UnitQuaternion::from_euler_angles(deg.to_radians(), 0.0, 0.0);
        let boards = [tilt(0.0), tilt(2.0), tilt(4.0), tilt(1.0), tilt(-3.0)];
        let p = still_pose(&boards).unwrap();
        assert_eq!(p.middle, tilt(4.0));
        assert!(
            (p.moved.to_degrees() - 7.0).abs() < 1e-3,
            "{}",
            p.moved.to_degrees()
        );
        let want: Vector3<f32> = boards.iter().map(|q| q.inverse() * Vector3::z()).sum();
        assert!((p.up - want).norm() < 1e-6);
        assert_eq!(still_pose(&[]), None);
        // Undoing the mounting: a board turned by its mounting gives the segment back.
        let seg = tilt(30.0);
        let b2s = UnitQuaternion::from_euler_angles(0.0, 0.3, -0.2);
        let board = seg * b2s;
        assert!(segment_orientation(&board, &b2s).angle_to(&seg) < 1e-6);
    }

    fn angle(a: &UnitQuaternion<f32>, b: &UnitQuaternion<f32>) -> f32 {
        a.angle_to(b).to_degrees()
    }

    #[test]
    fn axes_round_trip() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
        let m = segment_axes(&q);
        let back = from_axes(m.column(0).into(), m.column(1).into(), 0).unwrap();
        assert!(angle(&q, &back) < 1e-3);
        assert!(from_axes(Vector3::zeros(), Vector3::y(), 4) == Err(AlignmentError::Degenerate(4)));
    }

    #[test]
    fn hinge_axes_are_found_from_rates_alone() {
        // Two boards on a hinge about axis h (world), each mounted crooked; the proximal board
        // moves about varied axes, the distal adds the hinge rate.
        let m1 = UnitQuaternion::from_euler_angles(0.3, 0.2, -0.4);
        let m2 = UnitQuaternion::from_euler_angles(-0.2, 0.4, 0.1);
        let h = Vector3::y(); // hinge axis in the proximal segment's frame
        let (j1_true, j2_true) = (m1.inverse() * h, m2.inverse() * h);
        let mut rates = std::vec::Vec::new();
        let mut theta = 0.0f32;
        let dt = 0.01;
        for k in 0..1500 {
            let t = k as f32 * dt;
            // Proximal segment rate, its own axes.
            let w = Vector3::new(
                0.8 * (1.3 * t).sin(),
                0.5 * (0.7 * t).cos(),
                0.6 * (0.9 * t + 1.0).sin(),
            );
            let dtheta = 1.5 * (2.1 * t).cos();
            // Distal segment = seg1 · Rot(h, θ); its rate in its axes: Rot(h,θ)ᵀ w + h θ̇.
            let rel = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), theta);
            let w2 = rel.inverse() * w + h * dtheta;
            rates.push([m1.inverse() * w, m2.inverse() * w2]);
            theta += dtheta * dt;
        }
        let guess1 = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.2) * j1_true;
        let guess2 = UnitQuaternion::from_euler_angles(-0.3, 0.1, 0.2) * j2_true;
        let (j1, j2, rms) = hinge_axes(&rates, guess1, guess2).unwrap();
        let e1 = j1.angle(&j1_true).to_degrees();
        let e2 = j2.angle(&j2_true).to_degrees();
        assert!(
            e1 < 0.05 && e2 < 0.05 && rms < 1e-3,
            "{e1}° {e2}° rms {rms}"
        );
        assert_eq!(
            hinge_axes(&rates[..10], guess1, guess2),
            Err(AlignmentError::TooFewSamples(10, MIN_AXIS_SAMPLES))
        );
    }
}
