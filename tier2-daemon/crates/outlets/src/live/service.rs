//! The live view's service `npose` (foxglove.websocket.v1, capability `services`): a client
//! asks the daemon to re-take the N-pose, as the stdin line `npose` or SIGUSR1 do, and is
//! answered with the result.
//!
//! Protocol: the server lists the service in `advertiseServices` (JSON text); a call is a
//! binary frame `0x02 | service id (u32 LE) | call id (u32 LE) | encoding length (u32 LE) |
//! encoding | payload`; the answer a binary frame `0x03 |` the same fields `| payload`, or
//! `{"op":"serviceCallFailure","serviceId":…,"callId":…,"message":…}` for a call that could not
//! be made (unknown service, an encoding other than `json`, a payload that is not a JSON object,
//! the daemon stopping). The request is a JSON object, empty or `{"force": true}` (take the pose
//! even if it is no N-pose; the recorded stage says so). A refused re-take (someone moved, or
//! the pose is no N-pose) is an answer, `retaken: false`, with the reason. Parsing is a pure function of the bytes (the fuzz target and tests drive it).

use serde::Serialize;
use serde_json::json;

/// The service's id in `advertiseServices`.
pub const NPOSE_SERVICE_ID: u32 = 1;
/// Its name.
pub const NPOSE_SERVICE: &str = "npose";
/// Opcode of a client's service call request.
pub const OP_SERVICE_CALL_REQUEST: u8 = 0x02;
/// Opcode of the server's service call response.
pub const OP_SERVICE_CALL_RESPONSE: u8 = 0x03;
/// The only encoding the service takes and answers in.
pub const ENCODING: &str = "json";
/// Longest encoding name accepted (`json` is four bytes).
const MAX_ENCODING_BYTES: usize = 64;

const REQUEST_SCHEMA: &str = r#"{"type":"object","description":"Re-take the N-pose from the last 2 s (stand straight, arms hanging, still)","properties":{"force":{"type":"boolean","description":"take the pose even if it is no N-pose (a segment more than the threshold from vertical); the recorded stage says forced"}},"additionalProperties":false}"#;
const RESPONSE_SCHEMA: &str = r#"{"type":"object","properties":{"retaken":{"type":"boolean","description":"the N-pose was re-taken and is in use"},"message":{"type":"string","description":"each board's change, or why the N-pose was not re-taken"}},"required":["retaken","message"]}"#;

/// A service call request, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceCall {
    /// The service asked for.
    pub service_id: u32,
    /// The client's id of the call, echoed in the answer.
    pub call_id: u32,
    /// The request's encoding.
    pub encoding: String,
    /// The request.
    pub payload: Vec<u8>,
    /// The request's `force`: re-take even if the pose is no N-pose.
    pub force: bool,
}

/// Why a binary frame is no call the server can make; `ids` when the frame got as far as them
/// (then the answer is a `serviceCallFailure`, else a `status`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CallError {
    /// Service and call id, if read.
    pub ids: Option<(u32, u32)>,
    /// What was wrong.
    pub message: String,
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// The request's `force` (false when absent, or for an empty payload); why not, for anything
/// but a JSON object whose only field is a boolean `force`.
fn request_force(payload: &[u8]) -> Result<bool, String> {
    if payload.iter().all(u8::is_ascii_whitespace) {
        return Ok(false);
    }
    let Ok(object) = serde_json::from_slice::<serde_json::Map<String, serde_json::Value>>(payload)
    else {
        return Err("the request must be a JSON object ({} or {\"force\": true})".into());
    };
    if let Some(other) = object.keys().find(|k| *k != "force") {
        return Err(format!(
            "the request has a field {other:?}: it takes only \"force\" (true or false)"
        ));
    }
    match object.get("force") {
        None => Ok(false),
        Some(serde_json::Value::Bool(b)) => Ok(*b),
        Some(v) => Err(format!("\"force\" must be true or false, not {v}")),
    }
}

/// Parse a client's binary frame as a call of the `npose` service.
pub fn parse_call(frame: &[u8]) -> Result<ServiceCall, CallError> {
    let err = |ids, message: String| CallError { ids, message };
    match frame.first() {
        Some(&OP_SERVICE_CALL_REQUEST) => {}
        Some(op) => {
            return Err(err(
                None,
                format!(
                    "binary client message of opcode {op:#04x}: only service call requests \
                     (0x02) are accepted (capability clientPublish not offered)"
                ),
            ))
        }
        None => return Err(err(None, "empty binary client message".into())),
    }
    let (Some(service_id), Some(call_id), Some(len)) =
        (u32_at(frame, 1), u32_at(frame, 5), u32_at(frame, 9))
    else {
        return Err(err(
            None,
            format!(
                "service call request of {} bytes: shorter than its 13-byte header",
                frame.len()
            ),
        ));
    };
    let ids = Some((service_id, call_id));
    let len = len as usize;
    if len > MAX_ENCODING_BYTES || frame.len() < 13 + len {
        return Err(err(
            ids,
            format!(
                "service call request's encoding length {len} does not fit its {} bytes",
                frame.len()
            ),
        ));
    }
    let Ok(encoding) = std::str::from_utf8(&frame[13..13 + len]) else {
        return Err(err(
            ids,
            "service call request's encoding is not UTF-8".into(),
        ));
    };
    if service_id != NPOSE_SERVICE_ID {
        return Err(err(
            ids,
            format!(
                "no service with id {service_id} (offered: {NPOSE_SERVICE_ID}, {NPOSE_SERVICE})"
            ),
        ));
    }
    if encoding != ENCODING {
        return Err(err(
            ids,
            format!("{NPOSE_SERVICE}: encoding {encoding:?} not supported (only {ENCODING:?})"),
        ));
    }
    let payload = &frame[13 + len..];
    let force = request_force(payload).map_err(|m| err(ids, format!("{NPOSE_SERVICE}: {m}")))?;
    Ok(ServiceCall {
        service_id,
        call_id,
        encoding: encoding.to_string(),
        payload: payload.to_vec(),
        force,
    })
}

/// The `advertiseServices` message.
pub fn advertise() -> String {
    let definition = |name: &str, schema: &str| json!({"encoding": ENCODING, "schemaName": name, "schemaEncoding": "jsonschema", "schema": schema});
    json!({
        "op": "advertiseServices",
        "services": [{
            "id": NPOSE_SERVICE_ID,
            "name": NPOSE_SERVICE,
            "type": "etextile.NposeRetake",
            "request": definition("etextile.NposeRetakeRequest", REQUEST_SCHEMA),
            "response": definition("etextile.NposeRetakeResponse", RESPONSE_SCHEMA),
            // Older clients read these.
            "requestSchema": REQUEST_SCHEMA,
            "responseSchema": RESPONSE_SCHEMA,
        }],
    })
    .to_string()
}

/// What a call of `npose` is answered with.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct NposeAnswer {
    /// The N-pose was re-taken and is in use.
    pub retaken: bool,
    /// Each board's change, or why not.
    pub message: String,
}

/// The binary service call response to call `call_id` of `service_id`.
pub fn response(service_id: u32, call_id: u32, answer: &NposeAnswer) -> Vec<u8> {
    let payload = serde_json::to_vec(answer).unwrap_or_default();
    let mut out = Vec::with_capacity(13 + ENCODING.len() + payload.len());
    out.push(OP_SERVICE_CALL_RESPONSE);
    out.extend_from_slice(&service_id.to_le_bytes());
    out.extend_from_slice(&call_id.to_le_bytes());
    out.extend_from_slice(&(ENCODING.len() as u32).to_le_bytes());
    out.extend_from_slice(ENCODING.as_bytes());
    out.extend_from_slice(&payload);
    out
}

/// The `serviceCallFailure` message.
pub fn failure(service_id: u32, call_id: u32, message: &str) -> String {
    json!({"op": "serviceCallFailure", "serviceId": service_id, "callId": call_id, "message": message})
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(op: u8, service: u32, call: u32, encoding: &str, payload: &[u8]) -> Vec<u8> {
        let mut f = vec![op];
        f.extend_from_slice(&service.to_le_bytes());
        f.extend_from_slice(&call.to_le_bytes());
        f.extend_from_slice(&(encoding.len() as u32).to_le_bytes());
        f.extend_from_slice(encoding.as_bytes());
        f.extend_from_slice(payload);
        f
    }

    #[test]
    fn a_call_parses_and_its_answer_echoes_its_ids() {
        let c = parse_call(&frame(2, 1, 77, "json", b"{}")).unwrap();
        assert_eq!(
            (c.service_id, c.call_id, c.encoding.as_str()),
            (1, 77, "json")
        );
        assert!(!c.force);
        assert!(!parse_call(&frame(2, 1, 78, "json", b"")).unwrap().force);
        let forced = parse_call(&frame(2, 1, 79, "json", br#"{"force": true}"#)).unwrap();
        assert!(forced.force);
        let r = response(
            1,
            77,
            &NposeAnswer {
                retaken: false,
                message: "moved".into(),
            },
        );
        assert_eq!(r[0], 3);
        assert_eq!(u32_at(&r, 5), Some(77));
        assert_eq!(&r[13..17], b"json");
        let v: serde_json::Value = serde_json::from_slice(&r[17..]).unwrap();
        assert_eq!(v["retaken"], false);
    }

    #[test]
    fn bad_calls_say_what_was_wrong() {
        type Case = (Vec<u8>, Option<(u32, u32)>, &'static str);
        let cases: [Case; 9] = [
            (vec![], None, "empty"),
            (vec![1, 0, 0], None, "opcode 0x01"),
            (vec![2, 1, 0, 0, 0], None, "shorter than"),
            (
                frame(2, 9, 3, "json", b"{}"),
                Some((9, 3)),
                "no service with id 9",
            ),
            (
                frame(2, 1, 4, "cdr", b"{}"),
                Some((1, 4)),
                "encoding \"cdr\"",
            ),
            (frame(2, 1, 5, "json", b"[1]"), Some((1, 5)), "JSON object"),
            (
                frame(2, 1, 7, "json", br#"{"force":"yes"}"#),
                Some((1, 7)),
                "\"force\" must be true or false, not \"yes\"",
            ),
            (
                frame(2, 1, 8, "json", br#"{"forse":true}"#),
                Some((1, 8)),
                "a field \"forse\": it takes only \"force\"",
            ),
            (
                {
                    let mut f = frame(2, 1, 6, "json", b"");
                    f[9..13].copy_from_slice(&u32::MAX.to_le_bytes());
                    f
                },
                Some((1, 6)),
                "does not fit",
            ),
        ];
        for (f, ids, want) in cases {
            let e = parse_call(&f).unwrap_err();
            assert_eq!(e.ids, ids, "{f:?}");
            assert!(e.message.contains(want), "{}: {want}", e.message);
        }
    }

    #[test]
    fn the_advert_names_the_service_and_its_schemas() {
        let v: serde_json::Value = serde_json::from_str(&advertise()).unwrap();
        let s = &v["services"][0];
        assert_eq!(s["name"], "npose");
        for k in ["request", "response"] {
            let schema: serde_json::Value =
                serde_json::from_str(s[k]["schema"].as_str().unwrap()).unwrap();
            assert_eq!(schema["type"], "object");
        }
    }
}
