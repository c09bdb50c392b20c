//! JSON Schemas of every recorded channel.
//!
//! Messages are JSON (`json` message encoding, `jsonschema` schema encoding). Why JSON and not
//! protobuf: Foxglove reads its well-known schemas (`foxglove.SceneUpdate`,
//! `foxglove.FrameTransforms`) in either, but JSON needs no code generator, no compiled
//! descriptor set and no `protoc` on a fresh machine, any MCAP tool can print it, and our own
//! channels stay readable without our code. Its size cost is mostly recovered by zstd chunk
//! compression (see the crate docs for measured bytes per packet).
//!
//! The well-known schemas below describe the subset of Foxglove's fields we send, with
//! Foxglove's field names and types (docs.foxglove.dev, message schemas).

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

const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]}"#;
const VEC3: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}},"required":["x","y","z"]}"#;
const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}},"required":["x","y","z","w"]}"#;
const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}},"required":["r","g","b","a"]}"#;

fn pose() -> String {
    format!(
        r#"{{"type":"object","properties":{{"position":{VEC3},"orientation":{QUAT}}},"required":["position","orientation"]}}"#
    )
}

/// Schema text for a schema name.
pub fn schema(name: &str) -> String {
    let pose = pose();
    match name {
        SCENE_UPDATE => format!(
            r#"{{"title":"foxglove.SceneUpdate","description":"Stick figure: a box for the torso, lines for the limbs","type":"object","properties":{{"deletions":{{"type":"array","items":{{"type":"object","properties":{{"timestamp":{TIME},"type":{{"type":"integer"}},"id":{{"type":"string"}}}}}}}},"entities":{{"type":"array","items":{{"type":"object","properties":{{"timestamp":{TIME},"frame_id":{{"type":"string"}},"id":{{"type":"string"}},"lifetime":{TIME},"frame_locked":{{"type":"boolean"}},"metadata":{{"type":"array","items":{{"type":"object","properties":{{"key":{{"type":"string"}},"value":{{"type":"string"}}}}}}}},"arrows":{{"type":"array"}},"cubes":{{"type":"array","items":{{"type":"object","properties":{{"pose":{pose},"size":{VEC3},"color":{COLOR}}}}}}},"spheres":{{"type":"array"}},"cylinders":{{"type":"array"}},"lines":{{"type":"array","items":{{"type":"object","properties":{{"type":{{"type":"integer","description":"0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"}},"pose":{pose},"thickness":{{"type":"number"}},"scale_invariant":{{"type":"boolean"}},"points":{{"type":"array","items":{VEC3}}},"color":{COLOR},"colors":{{"type":"array","items":{COLOR}}},"indices":{{"type":"array","items":{{"type":"integer"}}}}}}}}}},"triangles":{{"type":"array"}},"texts":{{"type":"array"}},"models":{{"type":"array"}}}}}}}}}},"required":["deletions","entities"]}}"#
        ),
        FRAME_TRANSFORMS => format!(
            r#"{{"title":"foxglove.FrameTransforms","description":"One frame per body segment","type":"object","properties":{{"transforms":{{"type":"array","items":{{"type":"object","properties":{{"timestamp":{TIME},"parent_frame_id":{{"type":"string"}},"child_frame_id":{{"type":"string"}},"translation":{VEC3},"rotation":{QUAT}}},"required":["timestamp","parent_frame_id","child_frame_id","translation","rotation"]}}}}}},"required":["transforms"]}}"#
        ),
        RAW_CHUNK => format!(
            r#"{{"title":"etextile.RawChunk","description":"Bytes exactly as one read of a bridge returned them; replayable","type":"object","properties":{{"timestamp":{TIME},"source":{{"type":"integer","description":"index of the source in the order given"}},"data":{{"type":"string","contentEncoding":"base64"}}}},"required":["timestamp","source","data"]}}"#
        ),
        PACKET => format!(
            r#"{{"title":"etextile.Packet","description":"One decoded frame, raw counts (protocol/SPEC.md)","type":"object","properties":{{"timestamp":{TIME},"sensor":{{"type":"integer"}},"kind":{{"type":"string","enum":["half","full","announce"]}},"seq":{{"type":"integer"}},"compass_frame":{{"type":"string"}},"faults":{{"type":"array","items":{{"type":"string"}}}},"saturated":{{"type":"array","items":{{"type":"string"}}}},"accel":{{"type":"array","items":{{"type":"integer"}}}},"gyro":{{"type":"array","items":{{"type":"integer"}},"description":"A x, A z, B y, B z ADC counts"}},"compass":{{"type":"array","items":{{"type":"integer"}},"description":"heading, pitch, roll in tenths of a degree"}},"vref":{{"type":"object","properties":{{"chip":{{"type":"string"}},"counts":{{"type":"integer"}}}}}},"announce":{{"type":"object"}}}},"required":["timestamp","sensor","kind","seq"]}}"#
        ),
        ORIENTATION => format!(
            r#"{{"title":"etextile.Orientation","description":"One sensor's orientation, board FLU to ENU","type":"object","properties":{{"timestamp":{TIME},"sensor":{{"type":"integer"}},"segment":{{"type":"string"}},"filter":{{"type":"string"}},"orientation":{QUAT},"heading_deg":{{"type":"number"}},"pitch_deg":{{"type":"number"}},"roll_deg":{{"type":"number"}},"frame":{{"type":"string"}},"limb":{VEC3}}},"required":["timestamp","sensor","orientation","limb"]}}"#
        ),
        DIAGNOSTICS => format!(
            r#"{{"title":"etextile.Diagnostics","description":"Decoder, source and per-sensor counters","type":"object","properties":{{"timestamp":{TIME},"frames_accepted":{{"type":"integer"}},"frames_rejected":{{"type":"integer"}},"crc_errors":{{"type":"integer"}},"bytes_discarded":{{"type":"integer"}},"bytes_dropped":{{"type":"integer"}},"sensors":{{"type":"array","items":{{"type":"object"}}}}}},"required":["timestamp"]}}"#
        ),
        _ => String::from(r#"{"type":"object"}"#),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_valid_json_with_its_title() {
        for name in [
            SCENE_UPDATE,
            FRAME_TRANSFORMS,
            RAW_CHUNK,
            PACKET,
            ORIENTATION,
            DIAGNOSTICS,
        ] {
            let v: serde_json::Value =
                serde_json::from_str(&schema(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(v["title"], name);
            assert_eq!(v["type"], "object");
        }
    }
}
