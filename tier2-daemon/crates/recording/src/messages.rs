//! The JSON messages recorded on each channel (schemas in [`crate::schemas`]).

use protocol::Packet;
use schemars::JsonSchema;
use serde::Serialize;
use tier2_pipeline::config::segment_name;

/// Foxglove's time: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, JsonSchema)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, < 10⁹.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds.
    pub fn from_ns(ns: u64) -> Time {
        Time {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// A 3-vector. Values are f32 — the estimates are — so JSON carries their shortest form
/// (about 9 digits) rather than a widened f64's 17.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct Vec3 {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
}

/// Round to five decimals (10 µm, or 10⁻⁵ of a unit vector ≈ 0.0006°): far below the
/// estimates' accuracy, and the short numbers halve the JSON the recorder formats and
/// compresses.
fn five_decimals(x: f32) -> f32 {
    if x.abs() < 1e6 {
        (x * 1e5).round() / 1e5
    } else {
        x
    }
}

impl From<[f32; 3]> for Vec3 {
    fn from(v: [f32; 3]) -> Vec3 {
        Vec3 {
            x: five_decimals(v[0]),
            y: five_decimals(v[1]),
            z: five_decimals(v[2]),
        }
    }
}

/// A quaternion, Foxglove's field order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct Quat {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
    /// w (scalar).
    pub w: f32,
}

impl From<nalgebra::UnitQuaternion<f32>> for Quat {
    fn from(q: nalgebra::UnitQuaternion<f32>) -> Quat {
        Quat {
            x: five_decimals(q.i),
            y: five_decimals(q.j),
            z: five_decimals(q.k),
            w: five_decimals(q.w),
        }
    }
}

pub use tier2_pipeline::diagnostics::frame_name;

/// A hip, knee or elbow: ISB Z-X-Y Cardan angles, degrees (fusion::body::isb).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct HingeAnglesMsg {
    /// The rotation sequence, `Z-X-Y` (ISB, Wu et al. 2002 and 2005; the knee as Grood &
    /// Suntay).
    pub sequence: &'static str,
    /// About the proximal segment's medio-lateral axis: flexion positive.
    pub flexion_deg: f32,
    /// About the floating axis: adduction positive (the elbow's carrying angle).
    pub adduction_deg: f32,
    /// About the distal segment's long axis: internal rotation positive.
    pub rotation_deg: f32,
}

/// A shoulder: ISB Y-X-Y angles of the humerus in the thorax, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct ShoulderAnglesMsg {
    /// The rotation sequence, `Y-X-Y` (ISB, Wu et al. 2005).
    pub sequence: &'static str,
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
            sequence: "Z-X-Y",
            flexion_deg: a.flexion.to_degrees(),
            adduction_deg: a.adduction.to_degrees(),
            rotation_deg: a.rotation.to_degrees(),
        }
    }
}

impl From<fusion::body::ShoulderAngles> for ShoulderAnglesMsg {
    fn from(a: fusion::body::ShoulderAngles) -> ShoulderAnglesMsg {
        ShoulderAnglesMsg {
            sequence: "Y-X-Y",
            plane_of_elevation_deg: a.plane_of_elevation.to_degrees(),
            elevation_deg: a.elevation.to_degrees(),
            axial_rotation_deg: a.axial_rotation.to_degrees(),
        }
    }
}

/// `etextile.JointAngles`: the figure's joint angles in ISB conventions (left joints with
/// mirrored signs, so a positive angle is the same movement on both sides) and where it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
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
    pub stance: &'static str,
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
            stance,
        }
    }
}

/// One board's alignment in [`BodyCalibrationMsg`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct SegmentAlignmentMsg {
    /// Sensor id.
    pub sensor: u8,
    /// Segment.
    pub segment: &'static str,
    /// Board axes → segment axes.
    pub board_to_segment: Quat,
    /// How far it turned from the alignment before, degrees.
    pub change_deg: f32,
}

/// `etextile.BodyCalibration`: the boards' alignment to their segments in force — at the
/// start (as configured or from `tier2 calibrate body`), whenever the N-pose is re-taken, and
/// every 2 s between (for viewers that join late; `taken_at` tells a repeat from a change).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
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
#[derive(Debug, Clone, Serialize, JsonSchema)]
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

/// `etextile.Packet`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct PacketMsg {
    /// Arrival time.
    pub timestamp: Time,
    /// Sensor id.
    pub sensor: u8,
    /// `half`, `full` or `announce`.
    pub kind: &'static str,
    /// Sequence number.
    pub seq: u8,
    /// Compass frame named by the header.
    pub compass_frame: &'static str,
    /// Devices flagged as not answering.
    pub faults: Flags,
    /// Gyro axes sent from the 1× output.
    pub saturated: Flags,
    /// ADXL345 counts (data packets).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel: Option<[i16; 3]>,
    /// Gyro counts A x, A z, B y, B z (data packets).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gyro: Option<[u16; 4]>,
    /// Compass words (full packets).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compass: Option<[i32; 3]>,
    /// Vref reading (full packets).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vref: Option<VrefMsg>,
    /// The announce fields (announce packets).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub announce: Option<AnnounceMsg>,
}

/// One chip's Vref.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct VrefMsg {
    /// `A` or `B`.
    pub chip: &'static str,
    /// Counts.
    pub counts: u16,
}

/// The announce, flattened.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct AnnounceMsg {
    /// Protocol version.
    pub protocol_version: u8,
    /// Firmware `major.minor.patch`.
    pub firmware: String,
    /// Data packets per second.
    pub sample_rate_hz: u16,
    /// Full packet every N.
    pub compass_every: u8,
    /// `±2g` … `±16g`.
    pub accel_range: &'static str,
    /// FULL_RES.
    pub accel_full_resolution: bool,
    /// Gyro mode.
    pub gyro_mode: &'static str,
    /// ADC reference, mV.
    pub adc_reference_mv: u16,
    /// Vref A, counts.
    pub vref_a: u16,
    /// Vref B, counts.
    pub vref_b: u16,
    /// Announce period in data packets.
    pub announce_every: u16,
}

/// Up to four flag names, serialised as a JSON array (no allocation per packet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Flags {
    names: [&'static str; 4],
    len: usize,
}

impl Flags {
    /// The names whose flag is set, in order.
    pub fn of(flags: [(bool, &'static str); 4]) -> Flags {
        let mut f = Flags::default();
        for (on, name) in flags {
            if on {
                f.names[f.len] = name;
                f.len += 1;
            }
        }
        f
    }

    /// The set names.
    pub fn names(&self) -> &[&'static str] {
        &self.names[..self.len]
    }
}

impl JsonSchema for Flags {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Flags".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({"type": "array", "items": {"type": "string"}})
    }
}

impl Serialize for Flags {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.names())
    }
}

impl PacketMsg {
    /// The message for `packet` received at `t_ns`.
    pub fn new(t_ns: u64, packet: &Packet) -> PacketMsg {
        let h = packet.header();
        let faults = Flags::of([
            (h.faults.accel, "accel"),
            (h.faults.gyro_a, "gyro_a"),
            (h.faults.gyro_b, "gyro_b"),
            (h.faults.compass, "compass"),
        ]);
        let saturated = Flags::of([
            (h.saturation.a_x, "a_x"),
            (h.saturation.a_z, "a_z"),
            (h.saturation.b_y, "b_y"),
            (h.saturation.b_z, "b_z"),
        ]);
        let mut msg = PacketMsg {
            timestamp: Time::from_ns(t_ns),
            sensor: h.sensor.get(),
            kind: "half",
            seq: h.seq,
            compass_frame: frame_name(h.compass_frame),
            faults,
            saturated,
            accel: None,
            gyro: None,
            compass: None,
            vref: None,
            announce: None,
        };
        let sample = |a: &protocol::AccelCounts, g: &protocol::GyroCounts| {
            ([a.x, a.y, a.z], [g.a_x, g.a_z, g.b_y, g.b_z])
        };
        match packet {
            Packet::Half(p) => {
                let (a, g) = sample(&p.accel, &p.gyro);
                msg.accel = Some(a);
                msg.gyro = Some(g);
            }
            Packet::Full(p) => {
                let (a, g) = sample(&p.accel, &p.gyro);
                msg.kind = "full";
                msg.accel = Some(a);
                msg.gyro = Some(g);
                msg.compass = Some([
                    i32::from(p.compass.heading),
                    i32::from(p.compass.pitch),
                    i32::from(p.compass.roll),
                ]);
                msg.vref = Some(VrefMsg {
                    chip: match p.vref.chip {
                        protocol::GyroChip::A => "A",
                        protocol::GyroChip::B => "B",
                    },
                    counts: p.vref.counts,
                });
            }
            Packet::Announce(p) => {
                let a = &p.announce;
                msg.kind = "announce";
                msg.announce = Some(AnnounceMsg {
                    protocol_version: a.protocol_version,
                    firmware: format!(
                        "{}.{}.{}",
                        a.firmware.major, a.firmware.minor, a.firmware.patch
                    ),
                    sample_rate_hz: a.sample_rate_hz,
                    compass_every: a.compass_every,
                    accel_range: match a.accel_range {
                        protocol::AccelRange::G2 => "±2g",
                        protocol::AccelRange::G4 => "±4g",
                        protocol::AccelRange::G8 => "±8g",
                        protocol::AccelRange::G16 => "±16g",
                    },
                    accel_full_resolution: a.accel_full_resolution,
                    gyro_mode: match a.gyro_mode {
                        protocol::GyroMode::Amplified4xWith1xFallback => "4x_with_1x_fallback",
                        protocol::GyroMode::Amplified4x => "4x",
                        protocol::GyroMode::Normal1x => "1x",
                    },
                    adc_reference_mv: a.adc_reference_mv,
                    vref_a: a.vref_a,
                    vref_b: a.vref_b,
                    announce_every: a.announce_every,
                });
            }
        }
        msg
    }
}

/// `etextile.Orientation`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct OrientationMsg {
    /// Sample time.
    pub timestamp: Time,
    /// Sensor id.
    pub sensor: u8,
    /// Body segment the sensor is on.
    pub segment: &'static str,
    /// Filter name.
    pub filter: &'static str,
    /// Board → ENU.
    pub orientation: Quat,
    /// Heading, degrees.
    pub heading_deg: f32,
    /// Pitch, degrees.
    pub pitch_deg: f32,
    /// Roll, degrees.
    pub roll_deg: f32,
    /// Frame of the angles.
    pub frame: &'static str,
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
            segment: segment_name(est.segment),
            filter,
            orientation: Quat::from(est.board),
            heading_deg: a.heading.to_degrees(),
            pitch_deg: a.pitch.to_degrees(),
            roll_deg: a.roll.to_degrees(),
            frame: frame_name(est.angles.frame),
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
                    segment: segment_name(b.segment),
                    board_to_segment: Quat::from(b.board_to_segment),
                    change_deg: b.change_deg,
                })
                .collect(),
        }
    }
}

/// `etextile.Diagnostics`: the pipeline's counters at one instant.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct DiagnosticsMsg<'a> {
    /// When.
    pub timestamp: Time,
    /// The counters.
    #[serde(flatten)]
    pub counters: &'a tier2_pipeline::Diagnostics,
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
