//! The stick figure as Foxglove's well-known messages: `foxglove.SceneUpdate` (a box for the
//! torso, one line list for the limbs) and `foxglove.FrameTransforms` (one frame per segment).
//! Field names and types are those of Foxglove's published schemas (`schemas/foxglove/`).

use serde::Serialize;

use crate::messages::{Quat, Time, Vec3};
use tier2_pipeline::figure::BodyFrame;

#[derive(Serialize)]
struct Color {
    r: f32,
    g: f32,
    b: f32,
    a: f32,
}

#[derive(Serialize)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

#[derive(Serialize)]
struct Cube {
    pose: Pose,
    size: Vec3,
    color: Color,
}

#[derive(Serialize)]
struct Line {
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f32,
    scale_invariant: bool,
    points: Vec<Vec3>,
    color: Color,
    colors: Vec<Color>,
    indices: Vec<u32>,
}

#[derive(Serialize)]
struct KeyValue {
    key: String,
    value: String,
}

#[derive(Serialize)]
struct Entity {
    timestamp: Time,
    frame_id: &'static str,
    id: String,
    lifetime: Time,
    frame_locked: bool,
    metadata: Vec<KeyValue>,
    arrows: [(); 0],
    cubes: Vec<Cube>,
    spheres: [(); 0],
    cylinders: [(); 0],
    lines: Vec<Line>,
    triangles: [(); 0],
    texts: [(); 0],
    models: [(); 0],
}

/// `foxglove.SceneUpdate`.
#[derive(Serialize)]
pub struct SceneUpdate {
    deletions: [(); 0],
    entities: Vec<Entity>,
}

#[derive(Serialize)]
struct Transform {
    timestamp: Time,
    parent_frame_id: &'static str,
    child_frame_id: String,
    translation: Vec3,
    rotation: Quat,
}

/// `foxglove.FrameTransforms`.
#[derive(Serialize)]
pub struct FrameTransforms {
    transforms: Vec<Transform>,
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
        frame_id: WORLD_FRAME,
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
        parent_frame_id: WORLD_FRAME,
        child_frame_id: format!("{prefix}torso"),
        translation: Vec3::from(body.torso_center),
        rotation: Quat::from(body.torso_orientation),
    });
    for limb in &body.limbs {
        transforms.push(Transform {
            timestamp,
            parent_frame_id: WORLD_FRAME,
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
