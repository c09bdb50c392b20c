//! The JSON payloads tier2 records ([`crate::messages`], schemas in [`crate::schemas`]) back
//! into typed values: a packet message becomes the [`protocol::Packet`] it was made from.

use nalgebra::{Quaternion, UnitQuaternion};
use protocol::{
    AccelCounts, AccelRange, Announce, AnnouncePacket, CompassFrame, CompassWords, Faults,
    FirmwareVersion, FullPacket, GyroChip, GyroCounts, GyroMode, HalfPacket, Header, Packet,
    Saturation, SensorId, VrefReading,
};
use serde::Deserialize;

use super::{AlignmentChange, OrientationSample, SceneFrame};

#[derive(Deserialize)]
struct QuatJson {
    x: f32,
    y: f32,
    z: f32,
    w: f32,
}

#[derive(Deserialize)]
struct Vec3Json {
    x: f32,
    y: f32,
    z: f32,
}

fn quat(q: &QuatJson) -> Option<UnitQuaternion<f32>> {
    let v = Quaternion::new(q.w, q.x, q.y, q.z);
    let n = v.norm();
    (n.is_finite() && n > 1e-6).then(|| UnitQuaternion::from_quaternion(v))
}

fn v3(v: &Vec3Json) -> [f32; 3] {
    [v.x, v.y, v.z]
}

#[derive(Deserialize)]
struct TimeJson {
    sec: u32,
    nsec: u32,
}

#[derive(Deserialize)]
struct SegmentAlignmentJson {
    sensor: u8,
    board_to_segment: QuatJson,
}

#[derive(Deserialize)]
struct BodyCalibrationJson {
    taken_at: TimeJson,
    source: String,
    stage: String,
    sensors: Vec<SegmentAlignmentJson>,
}

/// An `etextile.BodyCalibration`; `None` if it is not one (a quaternion zero or not finite, a
/// sensor id past 15 or named twice, `nsec` not below 10⁹).
pub fn body_calibration(data: &[u8]) -> Option<AlignmentChange> {
    let c: BodyCalibrationJson = serde_json::from_slice(data).ok()?;
    if c.taken_at.nsec >= 1_000_000_000 {
        return None;
    }
    let mut sensors = std::collections::BTreeMap::new();
    for s in &c.sensors {
        SensorId::new(s.sensor)?;
        if sensors
            .insert(s.sensor, quat(&s.board_to_segment)?)
            .is_some()
        {
            return None;
        }
    }
    Some(AlignmentChange {
        t_ns: u64::from(c.taken_at.sec) * 1_000_000_000 + u64::from(c.taken_at.nsec),
        source: c.source,
        stage: c.stage,
        sensors,
    })
}

#[derive(Deserialize)]
struct OrientationJson {
    sensor: Option<u8>,
    filter: Option<String>,
    segment: String,
    orientation: QuatJson,
    limb: Vec3Json,
}

/// An `etextile.Orientation` of sensor `id` at `t_ns` (`truth`: a simulation's ground truth),
/// with its segment name; `None` if it is not one (its quaternion zero or not finite, or the
/// sensor or filter it names not the channel's).
pub fn orientation(
    id: u8,
    truth: bool,
    t_ns: u64,
    data: &[u8],
) -> Option<(String, OrientationSample)> {
    let o: OrientationJson = serde_json::from_slice(data).ok()?;
    let is_truth = o.filter.as_deref().map(|f| f == "truth");
    if o.sensor.is_some_and(|s| s != id) || is_truth.is_some_and(|t| t != truth) {
        return None;
    }
    let board = quat(&o.orientation)?;
    Some((
        o.segment,
        OrientationSample {
            t_ns,
            board,
            limb: v3(&o.limb),
        },
    ))
}

/// Packet kind as recorded.
#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum KindJson {
    Half,
    Full,
    Announce,
}

/// Compass frame as recorded ([`crate::messages::frame_name`]).
#[derive(Deserialize, Clone, Copy, Default)]
#[serde(rename_all = "snake_case")]
enum FrameJson {
    #[default]
    Level,
    UprightSideways,
    UprightFront,
}

/// Fault and saturation flag names as recorded.
#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum FlagJson {
    Accel,
    GyroA,
    GyroB,
    Compass,
    #[serde(rename = "a_x")]
    SaturatedAx,
    #[serde(rename = "a_z")]
    SaturatedAz,
    #[serde(rename = "b_y")]
    SaturatedBy,
    #[serde(rename = "b_z")]
    SaturatedBz,
}

#[derive(Deserialize)]
struct VrefJson {
    chip: String,
    counts: u16,
}

#[derive(Deserialize)]
struct AnnounceJson {
    protocol_version: u8,
    firmware: String,
    sample_rate_hz: u16,
    compass_every: u8,
    accel_range: String,
    accel_full_resolution: bool,
    gyro_mode: String,
    adc_reference_mv: u16,
    vref_a: u16,
    vref_b: u16,
    announce_every: u16,
}

#[derive(Deserialize)]
struct PacketJson {
    sensor: u8,
    kind: KindJson,
    seq: u8,
    #[serde(default)]
    compass_frame: FrameJson,
    #[serde(default)]
    faults: Vec<FlagJson>,
    #[serde(default)]
    saturated: Vec<FlagJson>,
    accel: Option<[i16; 3]>,
    gyro: Option<[u16; 4]>,
    compass: Option<[i32; 3]>,
    vref: Option<VrefJson>,
    announce: Option<AnnounceJson>,
}

fn announce(a: &AnnounceJson) -> Option<Announce> {
    let mut firmware = a.firmware.split('.').map(|p| p.parse::<u8>().ok());
    let (major, minor, patch) = (firmware.next()??, firmware.next()??, firmware.next()??);
    if firmware.next().is_some() {
        return None;
    }
    Some(Announce {
        protocol_version: a.protocol_version,
        firmware: FirmwareVersion {
            major,
            minor,
            patch,
        },
        sample_rate_hz: a.sample_rate_hz,
        compass_every: a.compass_every,
        accel_range: match a.accel_range.as_str() {
            "±2g" => AccelRange::G2,
            "±4g" => AccelRange::G4,
            "±8g" => AccelRange::G8,
            "±16g" => AccelRange::G16,
            _ => return None,
        },
        accel_full_resolution: a.accel_full_resolution,
        gyro_mode: match a.gyro_mode.as_str() {
            "4x_with_1x_fallback" => GyroMode::Amplified4xWith1xFallback,
            "4x" => GyroMode::Amplified4x,
            "1x" => GyroMode::Normal1x,
            _ => return None,
        },
        adc_reference_mv: a.adc_reference_mv,
        vref_a: a.vref_a,
        vref_b: a.vref_b,
        announce_every: a.announce_every,
    })
}

/// An `etextile.Packet` back into the packet it was recorded from; `None` if it is not one
/// (a field missing for its kind, a value out of its wire range, an unknown name).
pub fn packet(data: &[u8]) -> Option<Packet> {
    let p: PacketJson = serde_json::from_slice(data).ok()?;
    let has = |set: &[FlagJson], f: FlagJson| set.contains(&f);
    let header = Header {
        sensor: SensorId::new(p.sensor)?,
        compass_frame: match p.compass_frame {
            FrameJson::Level => CompassFrame::Level,
            FrameJson::UprightSideways => CompassFrame::UprightSideways,
            FrameJson::UprightFront => CompassFrame::UprightFront,
        },
        faults: Faults {
            accel: has(&p.faults, FlagJson::Accel),
            gyro_a: has(&p.faults, FlagJson::GyroA),
            gyro_b: has(&p.faults, FlagJson::GyroB),
            compass: has(&p.faults, FlagJson::Compass),
        },
        saturation: Saturation {
            a_x: has(&p.saturated, FlagJson::SaturatedAx),
            a_z: has(&p.saturated, FlagJson::SaturatedAz),
            b_y: has(&p.saturated, FlagJson::SaturatedBy),
            b_z: has(&p.saturated, FlagJson::SaturatedBz),
        },
        seq: p.seq,
    };
    let sample = || {
        let [x, y, z] = p.accel?;
        let [a_x, a_z, b_y, b_z] = p.gyro?;
        Some((AccelCounts { x, y, z }, GyroCounts { a_x, a_z, b_y, b_z }))
    };
    Some(match p.kind {
        KindJson::Half => {
            let (accel, gyro) = sample()?;
            Packet::Half(HalfPacket {
                header,
                accel,
                gyro,
            })
        }
        KindJson::Full => {
            let (accel, gyro) = sample()?;
            let [heading, pitch, roll] = p.compass?;
            let vref = p.vref.as_ref()?;
            Packet::Full(FullPacket {
                header,
                accel,
                gyro,
                compass: CompassWords {
                    heading: u16::try_from(heading).ok()?,
                    pitch: i16::try_from(pitch).ok()?,
                    roll: i16::try_from(roll).ok()?,
                },
                vref: VrefReading {
                    chip: match vref.chip.as_str() {
                        "A" => GyroChip::A,
                        "B" => GyroChip::B,
                        _ => return None,
                    },
                    counts: vref.counts,
                },
            })
        }
        KindJson::Announce => Packet::Announce(AnnouncePacket {
            header,
            announce: announce(p.announce.as_ref()?)?,
        }),
    })
}

#[derive(Deserialize)]
struct RawJson {
    source: usize,
    data: String,
}

/// An `etextile.RawChunk`: its source index and bytes.
pub fn raw(data: &[u8]) -> Option<(usize, Vec<u8>)> {
    let r: RawJson = serde_json::from_slice(data).ok()?;
    Some((r.source, crate::messages::unbase64(&r.data)?))
}

#[derive(Deserialize)]
struct PoseJson {
    position: Vec3Json,
    orientation: QuatJson,
}

#[derive(Deserialize)]
struct CubeJson {
    pose: PoseJson,
    size: Vec3Json,
}

#[derive(Deserialize)]
struct LineJson {
    points: Vec<Vec3Json>,
}

#[derive(Deserialize)]
struct EntityJson {
    #[serde(default)]
    cubes: Vec<CubeJson>,
    #[serde(default)]
    lines: Vec<LineJson>,
}

#[derive(Deserialize)]
struct SceneJson {
    entities: Vec<EntityJson>,
}

/// A `foxglove.SceneUpdate` of the stick figure. `Err(())`: not a scene update; `Ok(None)`:
/// one without the figure (no entity or no torso box).
#[allow(clippy::result_unit_err)]
pub fn scene(t_ns: u64, data: &[u8]) -> Result<Option<SceneFrame>, ()> {
    let s: SceneJson = serde_json::from_slice(data).map_err(|_| ())?;
    let frame = (|| {
        let e = s.entities.first()?;
        let cube = e.cubes.first()?;
        let mut segments = Vec::new();
        for line in &e.lines {
            for pair in line.points.chunks_exact(2) {
                segments.push((v3(&pair[0]), v3(&pair[1])));
            }
        }
        Some(SceneFrame {
            t_ns,
            segments,
            torso_center: v3(&cube.pose.position),
            torso: quat(&cube.pose.orientation)?,
            torso_size: v3(&cube.size),
        })
    })();
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::PacketMsg;

    fn header(sensor: u8, seq: u8) -> Header {
        Header {
            sensor: SensorId::new(sensor).unwrap(),
            compass_frame: CompassFrame::UprightFront,
            faults: Faults {
                gyro_b: true,
                compass: true,
                ..Faults::default()
            },
            saturation: Saturation {
                a_z: true,
                b_y: true,
                ..Saturation::default()
            },
            seq,
        }
    }

    /// Every kind survives the recorder's JSON: the packet read back is the packet written.
    #[test]
    fn packets_round_trip_through_the_recorded_json() {
        let accel = AccelCounts {
            x: -4096,
            y: 17,
            z: 4095,
        };
        let gyro = GyroCounts {
            a_x: 0,
            a_z: 1023,
            b_y: 380,
            b_z: 381,
        };
        let packets = [
            Packet::Half(HalfPacket {
                header: header(0, 255),
                accel,
                gyro,
            }),
            Packet::Full(FullPacket {
                header: header(15, 3),
                accel,
                gyro,
                compass: CompassWords {
                    heading: 3599,
                    pitch: -900,
                    roll: 1800,
                },
                vref: VrefReading {
                    chip: GyroChip::B,
                    counts: 512,
                },
            }),
            Packet::Announce(AnnouncePacket {
                header: header(7, 0),
                announce: Announce {
                    protocol_version: 2,
                    firmware: FirmwareVersion {
                        major: 1,
                        minor: 20,
                        patch: 255,
                    },
                    sample_rate_hz: 60,
                    compass_every: 6,
                    accel_range: AccelRange::G8,
                    accel_full_resolution: true,
                    gyro_mode: GyroMode::Amplified4x,
                    adc_reference_mv: 3300,
                    vref_a: 380,
                    vref_b: 381,
                    announce_every: 600,
                },
            }),
        ];
        for p in packets {
            let json = serde_json::to_vec(&PacketMsg::new(12, &p)).unwrap();
            assert_eq!(packet(&json), Some(p));
        }
    }

    #[test]
    fn malformed_packets_are_refused() {
        for bad in [
            &br#"{"sensor":16,"kind":"half","seq":0,"accel":[0,0,0],"gyro":[0,0,0,0]}"#[..],
            br#"{"sensor":1,"kind":"half","seq":0,"accel":[0,0,0]}"#,
            br#"{"sensor":1,"kind":"full","seq":0,"accel":[0,0,0],"gyro":[0,0,0,0],"compass":[70000,0,0],"vref":{"chip":"A","counts":1}}"#,
            br#"{"sensor":1,"kind":"half","seq":0,"faults":["fuse"],"accel":[0,0,0],"gyro":[0,0,0,0]}"#,
            br#"{"sensor":1,"kind":"quarter","seq":0}"#,
            b"not json",
        ] {
            assert_eq!(packet(bad), None, "{}", String::from_utf8_lossy(bad));
        }
    }
}
