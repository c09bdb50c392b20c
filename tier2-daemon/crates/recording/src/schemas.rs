//! JSON Schemas of every recorded channel.
//!
//! Messages are JSON (`json` message encoding, `jsonschema` schema encoding). Why JSON and not
//! protobuf: Foxglove reads its well-known schemas (`foxglove.SceneUpdate`,
//! `foxglove.FrameTransforms`) in either, but JSON needs no code generator, no compiled
//! descriptor set and no `protoc` on a fresh machine, any MCAP tool can print it, and our own
//! channels stay readable without our code. Its size cost is mostly recovered by zstd chunk
//! compression (see the crate docs for measured bytes per packet).
//!
//! Two sources, so that no schema is our reading of someone else's:
//! - the `foxglove.*` schemas are Foxglove's own, exported unchanged from the npm package
//!   `@foxglove/schemas` 2.1.0 (MIT, notice in `schemas/foxglove/LICENSE`);
//! - the `etextile.*` schemas are derived by `schemars` from the very serde types that are
//!   serialised, so they cannot drift from the messages.
//!
//! Foxglove's channel parser (`parseJsonSchema`) reads every property of an object and the
//! `items` of every array, and knows no `$ref`, no `anyOf` and no list of types; [`schema`]
//! therefore inlines every subschema and describes an optional field by its type alone (it is
//! left out when absent, never `null`). CI feeds every channel to that parser
//! (`tests/interop/`).

use schemars::generate::SchemaSettings;
use schemars::JsonSchema;
use serde_json::{Map, Value};

use crate::messages::DiagnosticsMsg;
use crate::messages::{BodyCalibrationMsg, JointAnglesMsg, OrientationMsg, PacketMsg, RawChunkMsg};

/// Foxglove's 3D scene schema name: spelled exactly, so the 3D panel draws it unasked.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// Foxglove's transform-tree schema name.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Raw bridge bytes as received.
pub const RAW_CHUNK: &str = "etextile.RawChunk";
/// One decoded packet.
pub const PACKET: &str = "etextile.Packet";
/// One sensor's estimated orientation.
pub const ORIENTATION: &str = "etextile.Orientation";
/// Pipeline counters.
pub const DIAGNOSTICS: &str = "etextile.Diagnostics";

/// ISB joint angles and the pelvis.
pub const JOINT_ANGLES: &str = "etextile.JointAngles";
/// The boards' alignment to their segments.
pub const BODY_CALIBRATION: &str = "etextile.BodyCalibration";

/// Every schema name a recording may carry.
pub const ALL: [&str; 8] = [
    SCENE_UPDATE,
    FRAME_TRANSFORMS,
    RAW_CHUNK,
    PACKET,
    ORIENTATION,
    DIAGNOSTICS,
    JOINT_ANGLES,
    BODY_CALIBRATION,
];

const FOXGLOVE_SCENE_UPDATE: &str = include_str!("../schemas/foxglove/SceneUpdate.json");
const FOXGLOVE_FRAME_TRANSFORMS: &str = include_str!("../schemas/foxglove/FrameTransforms.json");

/// Schema text for a schema name; `None` for a name the daemon does not write.
pub fn schema(name: &str) -> Option<String> {
    let derived = |mut v: Value, description: &str| {
        if let Value::Object(o) = &mut v {
            o.remove("$schema");
            o.insert("title".into(), Value::from(name));
            o.insert("description".into(), Value::from(description));
        }
        foxglove_compatible(&mut v);
        v.to_string()
    };
    Some(match name {
        // Foxglove's text, minified (the pretty-printed file is for reading).
        SCENE_UPDATE => minify(FOXGLOVE_SCENE_UPDATE),
        FRAME_TRANSFORMS => minify(FOXGLOVE_FRAME_TRANSFORMS),
        RAW_CHUNK => derived(
            derive::<RawChunkMsg>(),
            "Bytes exactly as one read of a bridge returned them; replayable",
        ),
        PACKET => derived(
            derive::<PacketMsg>(),
            "One decoded frame, raw counts (protocol/SPEC.md)",
        ),
        ORIENTATION => derived(
            derive::<OrientationMsg>(),
            "One sensor's orientation, board FLU to ENU",
        ),
        DIAGNOSTICS => derived(
            derive::<DiagnosticsMsg<'static>>(),
            "Decoder, source and per-sensor counters",
        ),
        JOINT_ANGLES => derived(
            derive::<JointAnglesMsg>(),
            "Joint angles in ISB conventions (sequence named per joint), degrees; pelvis ENU m",
        ),
        BODY_CALIBRATION => derived(
            derive::<BodyCalibrationMsg>(),
            "Each board's rotation to its segment from this time on",
        ),
        _ => return None,
    })
}

fn minify(text: &str) -> String {
    serde_json::from_str::<Value>(text)
        .map(|v| v.to_string())
        .unwrap_or_else(|_| text.to_string())
}

/// The serialisation schema of `T`, every subschema inlined.
fn derive<T: JsonSchema>() -> Value {
    let settings = SchemaSettings::draft07().for_serialize().with(|s| {
        s.inline_subschemas = true;
        s.meta_schema = None;
    });
    settings.into_generator().into_root_schema_for::<T>().into()
}

/// Rewrite what Foxglove's parser cannot read: `"type": [T, "null"]` becomes `T`, an
/// `anyOf` of one schema and `null` becomes that schema, and `format` (which it ignores,
/// e.g. `uint8`) stays.
fn foxglove_compatible(v: &mut Value) {
    match v {
        Value::Object(o) => {
            if let Some(Value::Array(types)) = o.get("type") {
                let kept: Vec<Value> = types.iter().filter(|t| *t != "null").cloned().collect();
                if kept.len() == 1 {
                    o.insert("type".into(), kept[0].clone());
                }
            }
            if let Some(Value::Array(alternatives)) = o.get("anyOf") {
                let kept: Vec<Value> = alternatives
                    .iter()
                    .filter(|a| a.get("type") != Some(&Value::from("null")))
                    .cloned()
                    .collect();
                if let [Value::Object(only)] = kept.as_slice() {
                    let only: Map<String, Value> = only.clone();
                    o.remove("anyOf");
                    for (k, val) in only {
                        o.entry(k).or_insert(val);
                    }
                }
            }
            for child in o.values_mut() {
                foxglove_compatible(child);
            }
        }
        Value::Array(a) => a.iter_mut().for_each(foxglove_compatible),
        _ => {}
    }
}

/// Places in `schema` that Foxglove's parser would refuse: an array without `items`, an
/// object without `properties`, a `$ref`, an `anyOf`/`oneOf` of non-constants or a list of
/// types. Each entry is a JSON path.
pub fn unreadable_parts(schema: &Value) -> Vec<String> {
    fn walk(v: &Value, path: &str, out: &mut Vec<String>) {
        let Value::Object(o) = v else { return };
        match o.get("type") {
            Some(Value::String(t)) if t == "array" && !o.contains_key("items") => {
                out.push(format!("{path}: array without items"))
            }
            Some(Value::String(t)) if t == "object" && !o.contains_key("properties") => {
                out.push(format!("{path}: object without properties"))
            }
            Some(Value::Array(_)) => out.push(format!("{path}: list of types")),
            _ => {}
        }
        if o.contains_key("$ref") || o.contains_key("anyOf") {
            out.push(format!("{path}: $ref or anyOf"));
        }
        if let Some(Value::Array(alts)) = o.get("oneOf") {
            if !alts
                .iter()
                .all(|a| a.get("const").is_some_and(Value::is_number))
            {
                out.push(format!("{path}: oneOf of non-constants"));
            }
        }
        if let Some(Value::Object(props)) = o.get("properties") {
            for (k, p) in props {
                walk(p, &format!("{path}.{k}"), out);
            }
        }
        if let Some(items) = o.get("items") {
            walk(items, &format!("{path}[]"), out);
        }
    }
    let mut out = Vec::new();
    walk(schema, "$", &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(name: &str) -> Value {
        let text = schema(name).unwrap_or_else(|| panic!("{name}: no schema"));
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    #[test]
    fn every_schema_is_an_object_titled_by_its_name() {
        for name in ALL {
            let v = parsed(name);
            assert_eq!(v["title"], name);
            assert_eq!(v["type"], "object");
        }
        assert_eq!(schema("etextile.Nothing"), None);
    }

    #[test]
    fn every_array_has_items_and_every_object_properties() {
        for name in ALL {
            let bad = unreadable_parts(&parsed(name));
            assert!(bad.is_empty(), "{name}: {bad:?}");
        }
        // The check itself finds what the issue found in the old schemas.
        let old = serde_json::json!({"type":"object","properties":{
            "arrows":{"type":"array"},"announce":{"type":"object"},
            "accel":{"type":["array","null"],"items":{"type":"integer"}}}});
        assert_eq!(unreadable_parts(&old).len(), 3);
    }

    #[test]
    fn derived_schemas_name_every_serialised_field() {
        let packet = parsed(PACKET);
        for field in [
            "timestamp",
            "sensor",
            "kind",
            "seq",
            "faults",
            "accel",
            "gyro",
            "compass",
            "vref",
            "announce",
        ] {
            assert!(packet["properties"].get(field).is_some(), "{field}");
        }
        // Optional fields are typed as what they carry, not as `null`.
        assert_eq!(packet["properties"]["accel"]["type"], "array");
        assert_eq!(packet["properties"]["announce"]["type"], "object");
        assert!(packet["properties"]["announce"]["properties"]["firmware"].is_object());
        let diag = parsed(DIAGNOSTICS);
        assert_eq!(diag["properties"]["sensors"]["items"]["type"], "object");
        assert!(diag["properties"]["sensors"]["items"]["properties"]["lost"].is_object());
    }

    #[test]
    fn foxglove_schemas_are_foxgloves_text() {
        let scene = parsed(SCENE_UPDATE);
        let entity = &scene["properties"]["entities"]["items"];
        assert_eq!(entity["title"], "foxglove.SceneEntity");
        for shape in [
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
        ] {
            assert!(entity["properties"][shape]["items"]["properties"].is_object());
        }
    }
}
