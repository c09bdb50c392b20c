//! The body a mocap user consumes, once per garment tick: the segments' orientations (the
//! boards' with the calibrated alignment removed) give the ISB joint angles
//! (`fusion::body::isb`), and the legs place the pelvis over the floor
//! (`fusion::body::root`: the stance foot held where it landed, floor at z = 0), which puts
//! the whole figure in the world. The wearer's proportions are the configuration's `[body]`
//! (from `height` and any measured lengths); the ankle sits `ANKLE_PER_SHIN` of the shin above
//! the sole (Winter: ankle height 0.039 H, shin 0.246 H).
//!
//! The same code serves the live pipeline, `simulate`'s truth, `export` and `plot`: the one
//! place the placed body is built ([`Figure::place`], [`stick_figure`]).

use fusion::body::root::{Foot, RootEstimate, RootTracker};
use fusion::body::PerSegment;
use fusion::body::{Body, BodyDimensions, Joint, JointAngles, Segment};
use nalgebra::{UnitQuaternion, Vector3};

/// Segment orientations by [`Segment::index`] (segment → ENU); `None` where not known yet.
pub type Segments = PerSegment<Option<UnitQuaternion<f32>>>;

/// One segment of the stick figure, in the world frame (ENU, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentPose {
    /// Frame name, e.g. `left_forearm`.
    pub name: &'static str,
    /// Proximal joint.
    pub start: [f32; 3],
    /// Distal joint.
    pub end: [f32; 3],
    /// Segment orientation (board → ENU of its sensor, or the segment frame).
    pub orientation: UnitQuaternion<f32>,
}

/// The whole stick figure at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyFrame {
    /// Torso box centre.
    pub torso_center: [f32; 3],
    /// Torso orientation.
    pub torso_orientation: UnitQuaternion<f32>,
    /// Torso box size (x forward/depth, y width, z height), m.
    pub torso_size: [f32; 3],
    /// The limb segments.
    pub limbs: Vec<SegmentPose>,
}

/// The placed body at one tick: what every consumer of the body (scene, export, plot, VMC)
/// takes.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedBody {
    /// When, pipeline ns.
    pub t_ns: u64,
    /// The segment orientations it was built from.
    pub segments: Segments,
    /// The stick figure in the world.
    pub frame: BodyFrame,
    /// Joint angles and the pelvis, when all nine segments are known.
    pub placed: Placed,
    /// The proportions.
    pub dims: BodyDimensions,
}

/// The stick figure for these segment orientations with its torso box centre at `center`
/// (ENU, m): a segment never seen hangs straight down, a missing torso stands upright facing
/// north.
pub fn stick_figure(body: &Body, segments: &Segments, center: Vector3<f32>) -> BodyFrame {
    let torso = segments[0].unwrap_or_else(|| rest_orientation(Segment::Torso));
    let mut limbs = [[0.0, 0.0, -1.0]; 8];
    for (i, q) in segments[1..].iter().enumerate() {
        if let Some(q) = q {
            let v = q * Vector3::x();
            limbs[i] = [v.x, v.y, v.z];
        }
    }
    let pose = body.pose_from_vectors(&torso, &limbs);
    let d = body.dims;
    let at = |j: Joint| {
        let p = pose.joint(j);
        [p[0] + center.x, p[1] + center.y, p[2] + center.z]
    };
    BodyFrame {
        torso_center: [center.x, center.y, center.z],
        torso_orientation: torso,
        torso_size: [d.torso_length, d.shoulder_width, d.torso_depth],
        limbs: Segment::ALL
            .iter()
            .filter_map(|&seg| {
                let (a, b) = seg.joints()?;
                Some(SegmentPose {
                    name: seg.name(),
                    start: at(a),
                    end: at(b),
                    orientation: segments[seg.index()].unwrap_or_else(UnitQuaternion::identity),
                })
            })
            .collect(),
    }
}

/// Ankle height per shin length (Winter's table 4.1: 0.039 H / 0.246 H).
pub const ANKLE_PER_SHIN: f32 = 0.039 / 0.246;

/// The ankle joint above the sole for these proportions, m.
pub fn ankle_height(d: &BodyDimensions) -> f32 {
    ANKLE_PER_SHIN * d.shin
}

/// Segment frames standing straight, facing north, limbs hanging (segment → ENU).
pub fn rest_orientation(s: Segment) -> UnitQuaternion<f32> {
    use nalgebra::{Matrix3, Rotation3};
    let m = if s == Segment::Torso {
        // x up, y east (the wearer's right), z north (front).
        Matrix3::from_columns(&[Vector3::z(), Vector3::x(), Vector3::y()])
    } else {
        // x down, z north (front), y = z × x = west.
        Matrix3::from_columns(&[-Vector3::z(), -Vector3::x(), Vector3::y()])
    };
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// The figure at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    /// Joint angles, when all nine segments are known.
    pub angles: Option<JointAngles>,
    /// The pelvis from the legs, when all nine segments are known.
    pub root: Option<RootEstimate>,
    /// World position of the torso box centre (the figure's joints are relative to it).
    pub torso_center: Vector3<f32>,
}

/// Tracks the figure over ticks (module docs).
#[derive(Debug, Clone)]
pub struct Figure {
    body: Body,
    root: RootTracker,
    shins: [Option<(u64, UnitQuaternion<f32>)>; 2],
}

impl Figure {
    /// A figure of these proportions, its pelvis starting above the origin.
    pub fn new(dims: BodyDimensions) -> Figure {
        Figure {
            body: Body::new(dims),
            root: RootTracker::new(dims, ankle_height(&dims)),
            shins: [None; 2],
        }
    }

    /// Its proportions.
    pub fn dims(&self) -> BodyDimensions {
        self.body.dims
    }

    /// The placed body for the segments known at `t_ns`: [`Figure::update`] and the stick
    /// figure at the place it found.
    pub fn place(&mut self, t_ns: u64, segments: &Segments) -> PlacedBody {
        let placed = self.update(t_ns, segments);
        PlacedBody {
            t_ns,
            segments: *segments,
            frame: stick_figure(&self.body, segments, placed.torso_center),
            placed,
            dims: self.body.dims,
        }
    }

    /// The figure for the segments known at `t_ns` (segment → ENU, by [`Segment::index`]).
    pub fn update(
        &mut self,
        t_ns: u64,
        segments: &PerSegment<Option<UnitQuaternion<f32>>>,
    ) -> Placed {
        let d = self.body.dims;
        let standing = Vector3::new(
            0.0,
            0.0,
            ankle_height(&d) + d.shin + d.thigh + d.torso_length / 2.0,
        );
        let Some(all) = segments
            .iter()
            .copied()
            .collect::<Option<Vec<_>>>()
            .and_then(|v| <PerSegment<UnitQuaternion<f32>>>::try_from(v).ok())
        else {
            // Part of the garment silent: no angles, the figure stands on the floor.
            return Placed {
                angles: None,
                root: None,
                torso_center: standing,
            };
        };
        let mut rate = |k: usize, s: Segment| -> f32 {
            let now = (t_ns, all[s.index()]);
            let r = self.shins[k]
                .filter(|p| now.0 > p.0)
                .map(|p| (p.1.inverse() * now.1).angle() / ((now.0 - p.0) as f32 * 1e-9))
                .unwrap_or(0.0);
            self.shins[k] = Some(now);
            r
        };
        let rates = [rate(0, Segment::LeftShin), rate(1, Segment::RightShin)];
        let root = self.root.update(&all, rates);
        let pelvis_rel = Vector3::from(self.body.pose(&all).joint(Joint::Pelvis));
        let center = root.pelvis - pelvis_rel;
        Placed {
            angles: Some(JointAngles::from_segments(&all)),
            root: Some(root),
            torso_center: if center.iter().all(|v| v.is_finite()) {
                center
            } else {
                standing
            },
        }
    }
}

/// Lower-case name of a foot.
pub fn foot_name(f: Foot) -> &'static str {
    match f {
        Foot::Left => "left",
        Foot::Right => "right",
    }
}
