//! The stick figure as Foxglove's well-known messages: `foxglove.SceneUpdate` (a box for the
//! torso, one line list for the limbs) and `foxglove.FrameTransforms` (one frame per segment).
//! Field names and types are those of Foxglove's published schemas (`schemas/foxglove/`).

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::messages::{Quat, Time, Vec3};
use tier2_pipeline::figure::BodyFrame;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Color {
    pub(crate) r: f32,
    pub(crate) g: f32,
    pub(crate) b: f32,
    pub(crate) a: f32,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Pose {
    pub(crate) position: Vec3,
    pub(crate) orientation: Quat,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Cube {
    pub(crate) pose: Pose,
    pub(crate) size: Vec3,
    pub(crate) color: Color,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Line {
    #[serde(rename = "type")]
    pub(crate) kind: u8,
    pub(crate) pose: Pose,
    pub(crate) thickness: f32,
    pub(crate) scale_invariant: bool,
    pub(crate) points: Vec<Vec3>,
    pub(crate) color: Color,
    pub(crate) colors: Vec<Color>,
    pub(crate) indices: Vec<u32>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct KeyValue {
    pub(crate) key: String,
    pub(crate) value: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Entity {
    pub(crate) timestamp: Time,
    pub(crate) frame_id: Cow<'static, str>,
    pub(crate) id: String,
    pub(crate) lifetime: Time,
    pub(crate) frame_locked: bool,
    pub(crate) metadata: Vec<KeyValue>,
    pub(crate) arrows: [(); 0],
    pub(crate) cubes: Vec<Cube>,
    pub(crate) spheres: [(); 0],
    pub(crate) cylinders: [(); 0],
    pub(crate) lines: Vec<Line>,
    pub(crate) triangles: [(); 0],
    pub(crate) texts: [(); 0],
    pub(crate) models: [(); 0],
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SceneUpdate {
    pub(crate) deletions: [(); 0],
    pub(crate) entities: Vec<Entity>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Transform {
    pub(crate) timestamp: Time,
    pub(crate) parent_frame_id: Cow<'static, str>,
    pub(crate) child_frame_id: String,
    pub(crate) translation: Vec3,
    pub(crate) rotation: Quat,
}

/// `foxglove.FrameTransforms`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FrameTransforms {
    pub(crate) transforms: Vec<Transform>,
}

impl SceneUpdate {
    /// The stick figure this scene draws (read back from a recording): the first entity's
    /// torso box and line list; `None` without them or with a torso orientation that is no
    /// rotation.
    pub fn figure(&self, t_ns: u64) -> Option<crate::reader::track::SceneFrame> {
        let e = self.entities.first()?;
        let cube = e.cubes.first()?;
        let q = nalgebra::Quaternion::new(
            cube.pose.orientation.w,
            cube.pose.orientation.x,
            cube.pose.orientation.y,
            cube.pose.orientation.z,
        );
        let n = q.norm();
        if !(n.is_finite() && n > 1e-6) {
            return None;
        }
        let v = |p: &Vec3| [p.x, p.y, p.z];
        Some(crate::reader::track::SceneFrame {
            t_ns,
            segments: e
                .lines
                .iter()
                .flat_map(|l| l.points.chunks_exact(2).map(|p| (v(&p[0]), v(&p[1]))))
                .collect(),
            torso_center: v(&cube.pose.position),
            torso: nalgebra::UnitQuaternion::from_quaternion(q),
            torso_size: v(&cube.size),
        })
    }
}

/// The world frame every figure is drawn in.
pub const WORLD_FRAME: &str = "world";

fn identity() -> Quat {
    Quat {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    }
}

/// The figure `body` at `timestamp` as a scene (entity ids and frames named with `prefix`,
/// drawn in `color`) and as a transform tree.
pub fn foxglove_body(
    timestamp: Time,
    body: &BodyFrame,
    prefix: &str,
    [r, g, b, a]: [f32; 4],
) -> (SceneUpdate, FrameTransforms) {
    let color = || Color { r, g, b, a };
    let mut points = Vec::with_capacity(body.limbs.len() * 2);
    for limb in &body.limbs {
        points.push(Vec3::from(limb.start));
        points.push(Vec3::from(limb.end));
    }
    let entity = Entity {
        timestamp,
        frame_id: Cow::Borrowed(WORLD_FRAME),
        id: format!("{prefix}body"),
        lifetime: Time { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: Vec::new(),
        arrows: [],
        cubes: vec![Cube {
            pose: Pose {
                position: Vec3::from(body.torso_center),
                orientation: Quat::from(body.torso_orientation),
            },
            size: Vec3::from(body.torso_size),
            color: color(),
        }],
        spheres: [],
        cylinders: [],
        lines: vec![Line {
            kind: 2, // LINE_LIST: one segment per limb
            pose: Pose {
                position: Vec3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                },
                orientation: identity(),
            },
            thickness: 0.03,
            scale_invariant: false,
            points,
            color: color(),
            colors: Vec::new(),
            indices: Vec::new(),
        }],
        triangles: [],
        texts: [],
        models: [],
    };
    let mut transforms = Vec::with_capacity(body.limbs.len() + 1);
    transforms.push(Transform {
        timestamp,
        parent_frame_id: Cow::Borrowed(WORLD_FRAME),
        child_frame_id: format!("{prefix}torso"),
        translation: Vec3::from(body.torso_center),
        rotation: Quat::from(body.torso_orientation),
    });
    for limb in &body.limbs {
        transforms.push(Transform {
            timestamp,
            parent_frame_id: Cow::Borrowed(WORLD_FRAME),
            child_frame_id: format!("{prefix}{}", limb.name),
            translation: Vec3::from(limb.start),
            rotation: Quat::from(limb.orientation),
        });
    }
    (
        SceneUpdate {
            deletions: [],
            entities: vec![entity],
        },
        FrameTransforms { transforms },
    )
}
