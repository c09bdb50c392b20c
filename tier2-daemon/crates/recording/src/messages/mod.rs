//! The JSON messages recorded on each channel, one type per message: the writer serialises it,
//! the reader deserialises the same type (schemas in [`crate::schemas`], derived from it).
//! Names on the wire (segments, filters, packet kinds, ranges) are `Cow<'static, str>`:
//! written without allocating, read into owned strings.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

mod basic;
mod packet;

pub use basic::{Name, Quat, Time, Vec3};

pub use packet::{AnnounceMsg, Flags, PacketMsg, VrefMsg};
pub use tier2_pipeline::diagnostics::frame_name;

/// A hip, knee or elbow: ISB Z-X-Y Cardan angles, degrees (fusion::body::isb).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct HingeAnglesMsg {
    /// The rotation sequence, `Z-X-Y` (ISB, Wu et al. 2002 and 2005; the knee as Grood &
    /// Suntay).
    pub sequence: Name,
    /// About the proximal segment's medio-lateral axis: flexion positive.
    pub flexion_deg: f32,
    /// About the floating axis: adduction positive (the elbow's carrying angle).
    pub adduction_deg: f32,
    /// About the distal segment's long axis: internal rotation positive.
    pub rotation_deg: f32,
}

/// A shoulder: ISB Y-X-Y angles of the humerus in the thorax, degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ShoulderAnglesMsg {
    /// The rotation sequence, `Y-X-Y` (ISB, Wu et al. 2005).
    pub sequence: Name,
    /// Plane of elevation (0: abduction in the frontal plane, 90: forward flexion).
    pub plane_of_elevation_deg: f32,
    /// Elevation from hanging, 0..180.
    pub elevation_deg: f32,
    /// Axial rotation, internal positive.
    pub axial_rotation_deg: f32,
}

impl From<fusion::body::ZxyAngles> for HingeAnglesMsg {
    fn from(a: fusion::body::ZxyAngles) -> HingeAnglesMsg {
        HingeAnglesMsg {
            sequence: "Z-X-Y".into(),
            flexion_deg: a.flexion.to_degrees(),
            adduction_deg: a.adduction.to_degrees(),
            rotation_deg: a.rotation.to_degrees(),
        }
    }
}

impl From<fusion::body::ShoulderAngles> for ShoulderAnglesMsg {
    fn from(a: fusion::body::ShoulderAngles) -> ShoulderAnglesMsg {
        ShoulderAnglesMsg {
            sequence: "Y-X-Y".into(),
            plane_of_elevation_deg: a.plane_of_elevation.to_degrees(),
            elevation_deg: a.elevation.to_degrees(),
            axial_rotation_deg: a.axial_rotation.to_degrees(),
        }
    }
}

/// `etextile.JointAngles`: the figure's joint angles in ISB conventions (left joints with
/// mirrored signs, so a positive angle is the same movement on both sides) and where it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointAnglesMsg {
    /// When (the torso's estimate).
    pub timestamp: Time,
    /// Left shoulder.
    pub left_shoulder: ShoulderAnglesMsg,
    /// Right shoulder.
    pub right_shoulder: ShoulderAnglesMsg,
    /// Left elbow.
    pub left_elbow: HingeAnglesMsg,
    /// Right elbow.
    pub right_elbow: HingeAnglesMsg,
    /// Left hip (thigh in torso).
    pub left_hip: HingeAnglesMsg,
    /// Right hip.
    pub right_hip: HingeAnglesMsg,
    /// Left knee (shin in thigh).
    pub left_knee: HingeAnglesMsg,
    /// Right knee.
    pub right_knee: HingeAnglesMsg,
    /// The torso's long axis from the vertical, degrees.
    pub torso_inclination_deg: f32,
    /// The pelvis, ENU m, floor at z = 0 (placed from the stance foot).
    pub pelvis: Vec3,
    /// The stance foot, `left` or `right`.
    pub stance: Name,
}

impl JointAnglesMsg {
    /// The message of `a`, with the pelvis placed at `pelvis` on `stance`.
    pub fn new(
        timestamp: Time,
        a: &fusion::body::JointAngles,
        pelvis: [f32; 3],
        stance: &'static str,
    ) -> JointAnglesMsg {
        JointAnglesMsg {
            timestamp,
            left_shoulder: a.shoulders[0].into(),
            right_shoulder: a.shoulders[1].into(),
            left_elbow: a.elbows[0].into(),
            right_elbow: a.elbows[1].into(),
            left_hip: a.hips[0].into(),
            right_hip: a.hips[1].into(),
            left_knee: a.knees[0].into(),
            right_knee: a.knees[1].into(),
            torso_inclination_deg: a.torso_inclination.to_degrees(),
            pelvis: Vec3::from(pelvis),
            stance: stance.into(),
        }
    }
}

/// One board's alignment in [`BodyCalibrationMsg`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SegmentAlignmentMsg {
    /// Sensor id.
    pub sensor: u8,
    /// Segment.
    pub segment: Name,
    /// Board axes → segment axes.
    pub board_to_segment: Quat,
    /// How far it turned from the alignment before, degrees.
    pub change_deg: f32,
}

/// `etextile.BodyCalibration`: the boards' alignment to their segments in force — at the
/// start (as configured or from `tier2 calibrate body`), whenever the N-pose is re-taken, and
/// every 2 s between (for viewers that join late; `taken_at` tells a repeat from a change).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BodyCalibrationMsg {
    /// When recorded.
    pub timestamp: Time,
    /// When this alignment took effect.
    pub taken_at: Time,
    /// Why: `configuration`, or what asked for the N-pose (`stdin`, `SIGUSR1`).
    pub source: String,
    /// The stages it came from (`mountings as configured`, `N-pose`, …).
    pub stage: String,
    /// Per board.
    pub sensors: Vec<SegmentAlignmentMsg>,
}

/// `etextile.RawChunk`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct RawChunkMsg {
    /// Arrival time.
    pub timestamp: Time,
    /// Source index.
    pub source: usize,
    /// Base64 of the bytes.
    pub data: String,
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for group in bytes.chunks(3) {
        let b = [
            group[0],
            *group.get(1).unwrap_or(&0),
            *group.get(2).unwrap_or(&0),
        ];
        let n = u32::from(b[0]) << 16 | u32::from(b[1]) << 8 | u32::from(b[2]);
        for i in 0..4 {
            if i <= group.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Decode standard base64; `None` on any character outside the alphabet or bad padding.
pub fn unbase64(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let bytes = text.as_bytes();
    if bytes.len() % 4 != 0 {
        return None;
    }
    let mut out = Vec::with_capacity(bytes.len() / 4 * 3);
    for (i, quad) in bytes.chunks(4).enumerate() {
        let last = i == bytes.len() / 4 - 1;
        let pad = quad.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 || (pad > 0 && !last) {
            return None;
        }
        let mut n = 0u32;
        for &c in &quad[..4 - pad] {
            n = n << 6 | value(c)?;
        }
        n <<= 6 * pad as u32;
        let got = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&got[..3 - pad]);
    }
    Some(out)
}

/// `etextile.Orientation`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct OrientationMsg {
    /// Sample time.
    pub timestamp: Time,
    /// Sensor id.
    pub sensor: u8,
    /// Body segment the sensor is on.
    pub segment: Name,
    /// Filter name.
    pub filter: Name,
    /// Board → ENU.
    pub orientation: Quat,
    /// Heading, degrees.
    pub heading_deg: f32,
    /// Pitch, degrees.
    pub pitch_deg: f32,
    /// Roll, degrees.
    pub roll_deg: f32,
    /// Frame of the angles.
    pub frame: Name,
    /// Limb unit vector, ENU.
    pub limb: Vec3,
}

impl OrientationMsg {
    /// The message of one estimate, recorded at Unix time `timestamp`.
    pub fn of(
        est: &tier2_pipeline::tracker::Estimate,
        filter: &'static str,
        timestamp: Time,
    ) -> Self {
        let a = est.angles.angles;
        OrientationMsg {
            timestamp,
            sensor: est.sensor.get(),
            segment: est.segment.name().into(),
            filter: filter.into(),
            orientation: Quat::from(est.board),
            heading_deg: a.heading.to_degrees(),
            pitch_deg: a.pitch.to_degrees(),
            roll_deg: a.roll.to_degrees(),
            frame: frame_name(est.angles.frame).into(),
            limb: Vec3::from(est.limb),
        }
    }
}

impl BodyCalibrationMsg {
    /// The message of an alignment, its pipeline times made Unix times by `time`.
    pub fn of(a: &tier2_pipeline::Alignment, time: impl Fn(u64) -> Time) -> Self {
        BodyCalibrationMsg {
            timestamp: time(a.t_ns),
            taken_at: time(a.taken_at_ns),
            source: a.source.clone(),
            stage: a.stage.clone(),
            sensors: a
                .boards
                .iter()
                .map(|b| SegmentAlignmentMsg {
                    sensor: b.sensor.get(),
                    segment: b.segment.name().into(),
                    board_to_segment: Quat::from(b.board_to_segment),
                    change_deg: b.change_deg,
                })
                .collect(),
        }
    }
}

/// `etextile.Diagnostics`: the pipeline's counters at one instant.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct DiagnosticsMsg<'a> {
    /// When.
    pub timestamp: Time,
    /// The counters.
    #[serde(flatten)]
    pub counters: std::borrow::Cow<'a, tier2_pipeline::Diagnostics>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors_and_round_trips() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
            assert_eq!(unbase64(coded).unwrap(), plain.as_bytes());
        }
        let all: Vec<u8> = (0..=255).collect();
        assert_eq!(unbase64(&base64(&all)).unwrap(), all);
        assert_eq!(unbase64("Zm9v!A=="), None);
        assert_eq!(unbase64("Zg==Zm8="), None);
        assert_eq!(unbase64("Zm9"), None);
    }
}
