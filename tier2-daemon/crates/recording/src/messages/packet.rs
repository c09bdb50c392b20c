//! `etextile.Packet`: one decoded frame, raw counts, and back. The names on the wire (kinds,
//! frames, flags, ranges, modes) are each written once, in the tables here, and read through
//! the same tables.

use protocol::{
    AccelCounts, AccelRange, Announce, AnnouncePacket, CompassWords, Faults, FirmwareVersion,
    FullPacket, GyroChip, GyroCounts, GyroMode, HalfPacket, Header, Packet, Saturation, SensorId,
    VrefReading,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use tier2_pipeline::diagnostics::{frame_from_name, frame_name};

use super::basic::{Name, Time};

/// `etextile.Packet`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct PacketMsg {
    /// Arrival time.
    pub timestamp: Time,
    /// Sensor id.
    pub sensor: u8,
    /// `half`, `full` or `announce`.
    pub kind: Name,
    /// Sequence number.
    pub seq: u8,
    /// Compass frame named by the header.
    pub compass_frame: Name,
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
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct VrefMsg {
    /// `A` or `B`.
    pub chip: Name,
    /// Counts.
    pub counts: u16,
}

/// The announce, flattened.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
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
    pub accel_range: Name,
    /// FULL_RES.
    pub accel_full_resolution: bool,
    /// Gyro mode.
    pub gyro_mode: Name,
    /// ADC reference, mV.
    pub adc_reference_mv: u16,
    /// Vref A, counts.
    pub vref_a: u16,
    /// Vref B, counts.
    pub vref_b: u16,
    /// Announce period in data packets.
    pub announce_every: u16,
}

/// The packet kinds by name.
const KINDS: [&str; 3] = ["half", "full", "announce"];
/// The fault flags by name, in the header's order (accel, gyro A, gyro B, compass).
const FAULT_NAMES: [&str; 4] = ["accel", "gyro_a", "gyro_b", "compass"];
/// The saturation flags by name, in the header's order (A x, A z, B y, B z).
const SATURATION_NAMES: [&str; 4] = ["a_x", "a_z", "b_y", "b_z"];
/// The gyro chips by name.
const CHIPS: [(GyroChip, &str); 2] = [(GyroChip::A, "A"), (GyroChip::B, "B")];
/// The accelerometer ranges by name.
const ACCEL_RANGES: [(AccelRange, &str); 4] = [
    (AccelRange::G2, "±2g"),
    (AccelRange::G4, "±4g"),
    (AccelRange::G8, "±8g"),
    (AccelRange::G16, "±16g"),
];
/// The gyro modes by name.
const GYRO_MODES: [(GyroMode, &str); 3] = [
    (GyroMode::Amplified4xWith1xFallback, "4x_with_1x_fallback"),
    (GyroMode::Amplified4x, "4x"),
    (GyroMode::Normal1x, "1x"),
];

fn name_of<T: PartialEq + Copy>(table: &[(T, &'static str)], value: T) -> &'static str {
    table
        .iter()
        .find(|(v, _)| *v == value)
        .map_or("unknown", |(_, n)| n)
}

fn value_of<T: Copy>(table: &[(T, &'static str)], name: &str) -> Option<T> {
    table.iter().find(|(_, n)| *n == name).map(|(v, _)| *v)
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

    /// Whether `name` is set.
    pub fn has(&self, name: &str) -> bool {
        self.names().contains(&name)
    }

    /// The four flags of `table` as booleans, if every set name is one of them.
    fn bits(&self, table: [&str; 4]) -> Option<[bool; 4]> {
        self.names()
            .iter()
            .all(|n| table.contains(n))
            .then(|| table.map(|n| self.has(n)))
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

impl<'de> Deserialize<'de> for Flags {
    /// At most four distinct names of the fault or saturation tables.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Flags, D::Error> {
        use serde::de::Error;
        let names: Vec<String> = Vec::deserialize(d)?;
        let mut f = Flags::default();
        for n in &names {
            let known = FAULT_NAMES
                .iter()
                .chain(&SATURATION_NAMES)
                .find(|k| **k == n.as_str())
                .ok_or_else(|| D::Error::custom(format!("unknown flag `{n}`")))?;
            if f.has(known) || f.len == 4 {
                return Err(D::Error::custom(format!("flag `{n}` repeated")));
            }
            f.names[f.len] = known;
            f.len += 1;
        }
        Ok(f)
    }
}

impl PacketMsg {
    /// The message for `packet` received at `t_ns`.
    pub fn new(t_ns: u64, packet: &Packet) -> PacketMsg {
        let h = packet.header();
        let f = h.faults;
        let s = h.saturation;
        let pair =
            |on: [bool; 4], names: [&'static str; 4]| core::array::from_fn(|i| (on[i], names[i]));
        let faults = Flags::of(pair([f.accel, f.gyro_a, f.gyro_b, f.compass], FAULT_NAMES));
        let saturated = Flags::of(pair([s.a_x, s.a_z, s.b_y, s.b_z], SATURATION_NAMES));
        let mut msg = PacketMsg {
            timestamp: Time::from_ns(t_ns),
            sensor: h.sensor.get(),
            kind: KINDS[0].into(),
            seq: h.seq,
            compass_frame: frame_name(h.compass_frame).into(),
            faults,
            saturated,
            accel: None,
            gyro: None,
            compass: None,
            vref: None,
            announce: None,
        };
        let sample =
            |a: &AccelCounts, g: &GyroCounts| ([a.x, a.y, a.z], [g.a_x, g.a_z, g.b_y, g.b_z]);
        match packet {
            Packet::Half(p) => {
                let (a, g) = sample(&p.accel, &p.gyro);
                msg.accel = Some(a);
                msg.gyro = Some(g);
            }
            Packet::Full(p) => {
                let (a, g) = sample(&p.accel, &p.gyro);
                msg.kind = KINDS[1].into();
                msg.accel = Some(a);
                msg.gyro = Some(g);
                msg.compass = Some([
                    i32::from(p.compass.heading),
                    i32::from(p.compass.pitch),
                    i32::from(p.compass.roll),
                ]);
                msg.vref = Some(VrefMsg {
                    chip: name_of(&CHIPS, p.vref.chip).into(),
                    counts: p.vref.counts,
                });
            }
            Packet::Announce(p) => {
                let a = &p.announce;
                msg.kind = KINDS[2].into();
                msg.announce = Some(AnnounceMsg {
                    protocol_version: a.protocol_version,
                    firmware: format!(
                        "{}.{}.{}",
                        a.firmware.major, a.firmware.minor, a.firmware.patch
                    ),
                    sample_rate_hz: a.sample_rate_hz,
                    compass_every: a.compass_every,
                    accel_range: name_of(&ACCEL_RANGES, a.accel_range).into(),
                    accel_full_resolution: a.accel_full_resolution,
                    gyro_mode: name_of(&GYRO_MODES, a.gyro_mode).into(),
                    adc_reference_mv: a.adc_reference_mv,
                    vref_a: a.vref_a,
                    vref_b: a.vref_b,
                    announce_every: a.announce_every,
                });
            }
        }
        msg
    }

    /// The packet this message was recorded from; `None` if it is not one (a field missing
    /// for its kind, a value out of its wire range, an unknown name).
    pub fn packet(&self) -> Option<Packet> {
        let [accel, gyro_a, gyro_b, compass] = self.faults.bits(FAULT_NAMES)?;
        let [a_x, a_z, b_y, b_z] = self.saturated.bits(SATURATION_NAMES)?;
        let header = Header {
            sensor: SensorId::new(self.sensor)?,
            compass_frame: frame_from_name(&self.compass_frame)?,
            faults: Faults {
                accel,
                gyro_a,
                gyro_b,
                compass,
            },
            saturation: Saturation { a_x, a_z, b_y, b_z },
            seq: self.seq,
        };
        let sample = || {
            let [x, y, z] = self.accel?;
            let [a_x, a_z, b_y, b_z] = self.gyro?;
            Some((AccelCounts { x, y, z }, GyroCounts { a_x, a_z, b_y, b_z }))
        };
        Some(match KINDS.iter().position(|k| *k == self.kind)? {
            0 => {
                let (accel, gyro) = sample()?;
                Packet::Half(HalfPacket {
                    header,
                    accel,
                    gyro,
                })
            }
            1 => {
                let (accel, gyro) = sample()?;
                let [heading, pitch, roll] = self.compass?;
                let vref = self.vref.as_ref()?;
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
                        chip: value_of(&CHIPS, &vref.chip)?,
                        counts: vref.counts,
                    },
                })
            }
            _ => Packet::Announce(AnnouncePacket {
                header,
                announce: self.announce.as_ref()?.announce()?,
            }),
        })
    }
}

impl AnnounceMsg {
    fn announce(&self) -> Option<Announce> {
        let mut firmware = self.firmware.split('.').map(|p| p.parse::<u8>().ok());
        let (major, minor, patch) = (firmware.next()??, firmware.next()??, firmware.next()??);
        if firmware.next().is_some() {
            return None;
        }
        Some(Announce {
            protocol_version: self.protocol_version,
            firmware: FirmwareVersion {
                major,
                minor,
                patch,
            },
            sample_rate_hz: self.sample_rate_hz,
            compass_every: self.compass_every,
            accel_range: value_of(&ACCEL_RANGES, &self.accel_range)?,
            accel_full_resolution: self.accel_full_resolution,
            gyro_mode: value_of(&GYRO_MODES, &self.gyro_mode)?,
            adc_reference_mv: self.adc_reference_mv,
            vref_a: self.vref_a,
            vref_b: self.vref_b,
            announce_every: self.announce_every,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::CompassFrame;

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
            let back: PacketMsg = serde_json::from_slice(&json).unwrap();
            assert_eq!(back.packet(), Some(p));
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
            let back = serde_json::from_slice::<PacketMsg>(bad).ok().and_then(|m| m.packet());
            assert_eq!(back, None, "{}", String::from_utf8_lossy(bad));
        }
    }
}
