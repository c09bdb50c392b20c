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

impl SensorCalibration {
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
}
