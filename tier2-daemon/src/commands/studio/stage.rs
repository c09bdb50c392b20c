//! Performers side by side: each suit draws its figure at the world origin with frames named
//! `torso`, `left_forearm`, …; the studio renames every entity and frame `<suit>/…` (so two
//! suits never share a frame) and moves the figure `offset` metres (east), as JSON.

use serde_json::Value;

/// Rename and move the entities of a `foxglove.SceneUpdate`.
pub fn place_scene(scene: &mut Value, suit: &str, offset: [f64; 3]) {
    let Some(entities) = scene.get_mut("entities").and_then(Value::as_array_mut) else {
        return;
    };
    for e in entities {
        prefix(e, "id", suit);
        for kind in ["cubes", "lines", "arrows", "spheres", "cylinders", "texts"] {
            if let Some(items) = e.get_mut(kind).and_then(Value::as_array_mut) {
                for item in items {
                    if let Some(p) = item.pointer_mut("/pose/position") {
                        shift(p, offset);
                    }
                }
            }
        }
    }
}

/// Rename and move the frames of a `foxglove.FrameTransforms` (children of `world`).
pub fn place_transforms(tf: &mut Value, suit: &str, offset: [f64; 3]) {
    let Some(transforms) = tf.get_mut("transforms").and_then(Value::as_array_mut) else {
        return;
    };
    for t in transforms {
        prefix(t, "child_frame_id", suit);
        if t.get("parent_frame_id").and_then(Value::as_str)
            == Some(tier2_recording::scene::WORLD_FRAME)
        {
            if let Some(p) = t.get_mut("translation") {
                shift(p, offset);
            }
        } else {
            prefix(t, "parent_frame_id", suit);
        }
    }
}

fn prefix(v: &mut Value, field: &str, suit: &str) {
    if let Some(Value::String(s)) = v.get_mut(field) {
        *s = format!("{suit}/{s}");
    }
}

fn shift(p: &mut Value, offset: [f64; 3]) {
    for (axis, d) in ["x", "y", "z"].into_iter().zip(offset) {
        if let Some(x) = p.get(axis).and_then(Value::as_f64) {
            p[axis] = Value::from(x + d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fusion::body::SEGMENT_COUNT;
    use tier2_pipeline::figure::stick_figure;
    use tier2_pipeline::Pipeline;
    use tier2_recording::scene::foxglove_body;

    #[test]
    fn a_suit_figure_is_renamed_and_moved_whole() {
        let p = Pipeline::new(Default::default(), 1);
        let frame = stick_figure(
            &fusion::body::Body::new(p.config().body),
            &[None; SEGMENT_COUNT],
            nalgebra::Vector3::zeros(),
        );
        let (scene, tf) = foxglove_body(
            tier2_recording::messages::Time::from_ns(1),
            &frame,
            "",
            [1.0; 4],
        );
        let mut scene = serde_json::to_value(&scene).unwrap();
        let mut tf = serde_json::to_value(&tf).unwrap();
        let before = (scene.clone(), tf.clone());
        place_scene(&mut scene, "bob", [2.0, 0.0, 0.0]);
        place_transforms(&mut tf, "bob", [2.0, 0.0, 0.0]);
        let e = &scene["entities"][0];
        assert_eq!(e["id"], "bob/body");
        let x = |v: &Value| v.as_f64().unwrap();
        assert_eq!(
            x(&e["cubes"][0]["pose"]["position"]["x"]),
            x(&before.0["entities"][0]["cubes"][0]["pose"]["position"]["x"]) + 2.0
        );
        // Line points stay relative to the line's pose, which moves.
        assert_eq!(x(&e["lines"][0]["pose"]["position"]["x"]), 2.0);
        assert_eq!(
            e["lines"][0]["points"],
            before.0["entities"][0]["lines"][0]["points"]
        );
        for (t, b) in tf["transforms"]
            .as_array()
            .unwrap()
            .iter()
            .zip(before.1["transforms"].as_array().unwrap())
        {
            assert!(t["child_frame_id"].as_str().unwrap().starts_with("bob/"));
            assert_eq!(t["parent_frame_id"], "world");
            assert_eq!(x(&t["translation"]["x"]), x(&b["translation"]["x"]) + 2.0);
            assert_eq!(t["rotation"], b["rotation"]);
        }
    }
}
