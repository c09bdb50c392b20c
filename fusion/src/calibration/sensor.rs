//! One board's calibration, and the conversion of its packets into the estimator's SI samples.

use protocol::{CompassFrame, Packet, SensorId};

use super::{AccelCalibration, CompassMisalignment, GyroCalibration, GyroError};
use crate::compass::{from_words, to_words};
use crate::estimator::{CompassReading, ImuSample};

/// Everything calibrated about one Tier-1 board.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct SensorCalibration {
    /// The board.
    pub id: SensorId,
    /// ADXL345.
    #[cfg_attr(feature = "std", serde(default))]
    pub accel: AccelCalibration,
    /// LPR530AL pair.
    #[cfg_attr(feature = "std", serde(default))]
    pub gyro: GyroCalibration,
    /// HMC6343 pitch/roll offset against the board.
    #[cfg_attr(feature = "std", serde(default))]
    pub compass: CompassMisalignment,
}

/// Why a packet gave no sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketError {
    /// An announce packet: no measurements.
    NotData,
    /// A gyro chip is flagged faulty: the rates are unknown.
    Gyro(GyroError),
}

/// Why a calibration entry is unusable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InvalidCalibration {
    /// The id does not fit the header's four bits (possible after deserialising).
    SensorId(u8),
    /// An accelerometer sensitivity is not finite and positive, or a term is not finite.
    Accel,
    /// A gyro sensitivity is zero or a value is not finite.
    Gyro,
    /// A compass offset is not finite.
    Compass,
    /// A board's alignment to its segment is not a unit quaternion (board id).
    Alignment(u8),
}

impl core::fmt::Display for InvalidCalibration {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            InvalidCalibration::SensorId(id) => write!(f, "sensor id {id} is above 15"),
            InvalidCalibration::Accel => {
                f.write_str("accel: sensitivities must be finite and > 0, other terms finite")
            }
            InvalidCalibration::Gyro => {
                f.write_str("gyro: values must be finite, sensitivities non-zero")
            }
            InvalidCalibration::Compass => f.write_str("compass: offsets must be finite"),
            InvalidCalibration::Alignment(id) => write!(
                f,
                "sensor {id}: board_to_segment must be a unit quaternion [w, x, y, z] of finite numbers"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for InvalidCalibration {}

impl SensorCalibration {
    /// Check the entry (the daemon should call this on every loaded calibration).
    pub fn validate(&self) -> Result<(), InvalidCalibration> {
        if SensorId::new(self.id.get()).is_none() {
            return Err(InvalidCalibration::SensorId(self.id.get()));
        }
        let a = &self.accel;
        if !a.sensitivity_mg.iter().all(|s| s.is_finite() && *s > 0.0)
            || !a
                .offset_mg
                .iter()
                .chain(a.cross_mg.iter())
                .all(|v| v.is_finite())
        {
            return Err(InvalidCalibration::Accel);
        }
        let g = &self.gyro;
        let finite = g
            .zero_4x
            .iter()
            .chain(&g.zero_1x)
            .chain(&g.sens_4x)
            .chain(&g.sens_1x)
            .all(|v| v.is_finite());
        let nonzero = g.sens_4x.iter().chain(&g.sens_1x).all(|v| *v != 0.0);
        if !(finite && nonzero) {
            return Err(InvalidCalibration::Gyro);
        }
        if !(self.compass.pitch.is_finite() && self.compass.roll.is_finite()) {
            return Err(InvalidCalibration::Compass);
        }
        Ok(())
    }

    /// Datasheet values (calibration method A) for board `id`.
    pub fn datasheet(id: SensorId) -> SensorCalibration {
        SensorCalibration {
            id,
            accel: AccelCalibration::DATASHEET,
            gyro: GyroCalibration::DATASHEET,
            compass: CompassMisalignment::default(),
        }
    }

    /// The calibrated sample of a half or full packet, `dt` s after the previous one.
    ///
    /// Faults: a faulty gyro chip → [`PacketError::Gyro`]; a faulty accelerometer → accel
    /// `[NaN; 3]` (filters that need it refuse the sample; the thesis filter does not use it);
    /// a faulty compass → no compass reading. The misalignment correction applies to
    /// level-frame words only (it is measured there, sec. 3.4.3).
    pub fn imu_sample(&self, packet: &Packet, dt: f32) -> Result<ImuSample, PacketError> {
        let (header, accel, gyro, compass) = match packet {
            Packet::Half(p) => (&p.header, p.accel, p.gyro, None),
            Packet::Full(p) => (&p.header, p.accel, p.gyro, Some(p.compass)),
            Packet::Announce(_) => return Err(PacketError::NotData),
        };
        let rates = self
            .gyro
            .rates(&gyro, &header.saturation, &header.faults)
            .map_err(PacketError::Gyro)?;
        let accel = if header.faults.accel {
            [f32::NAN; 3]
        } else {
            self.accel.apply(accel)
        };
        let compass = match compass {
            Some(words) if !header.faults.compass => {
                let words = if header.compass_frame == CompassFrame::Level
                    && self.compass != CompassMisalignment::default()
                {
                    to_words(self.compass.correct(from_words(words)))
                } else {
                    words
                };
                Some(CompassReading {
                    words,
                    frame: header.compass_frame,
                })
            }
            _ => None,
        };
        Ok(ImuSample {
            dt,
            gyro: rates,
            accel,
            compass,
            mag: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{
        AccelCounts, CompassWords, Faults, FullPacket, GyroChip, GyroCounts, HalfPacket, Header,
        Saturation, VrefReading,
    };

    fn header(faults: Faults) -> Header {
        Header {
            sensor: SensorId::new(2).unwrap(),
            compass_frame: CompassFrame::Level,
            faults,
            saturation: Saturation::default(),
            seq: 0,
        }
    }

    #[test]
    fn packets_become_samples() {
        let cal = SensorCalibration::datasheet(SensorId::new(2).unwrap());
        let z = (cal.gyro.zero_4x[0] + 0.5) as u16;
        let gyro = GyroCounts {
            a_x: z,
            a_z: z,
            b_y: z,
            b_z: z,
        };
        let accel = AccelCounts { x: 0, y: 0, z: 256 };
        let half = Packet::Half(HalfPacket {
            header: header(Faults::default()),
            accel,
            gyro,
        });
        let s = cal.imu_sample(&half, 1.0 / 30.0).unwrap();
        assert!(s.compass.is_none() && s.gyro.iter().all(|w| w.abs() < 0.02));
        assert!((s.accel[2] - 9.79).abs() < 0.05, "{:?}", s.accel);
        let full = Packet::Full(FullPacket {
            header: header(Faults {
                accel: true,
                ..Faults::default()
            }),
            accel,
            gyro,
            compass: CompassWords {
                heading: 123,
                pitch: 4,
                roll: -5,
            },
            vref: VrefReading {
                chip: GyroChip::A,
                counts: 381,
            },
        });
        let s = cal.imu_sample(&full, 1.0 / 30.0).unwrap();
        assert_eq!(s.compass.unwrap().words.heading, 123);
        assert!(s.accel[0].is_nan());
        let bad = Packet::Half(HalfPacket {
            header: header(Faults {
                gyro_a: true,
                ..Faults::default()
            }),
            accel,
            gyro,
        });
        assert_eq!(
            cal.imu_sample(&bad, 0.1),
            Err(PacketError::Gyro(GyroError::ChipAFaulty))
        );
    }

    #[test]
    fn validation() {
        let good = SensorCalibration::datasheet(SensorId::new(2).unwrap());
        assert_eq!(good.validate(), Ok(()));
        let mut bad = good;
        bad.accel.sensitivity_mg[1] = -3.9;
        assert_eq!(bad.validate(), Err(InvalidCalibration::Accel));
        let mut bad = good;
        bad.gyro.sens_1x[2] = 0.0;
        assert_eq!(bad.validate(), Err(InvalidCalibration::Gyro));
        let mut bad = good;
        bad.compass.roll = f32::NAN;
        assert_eq!(bad.validate(), Err(InvalidCalibration::Compass));
    }
}
