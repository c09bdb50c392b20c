//! A sensor's data packets as calibration samples: counts usable for a fit (a faulted
//! device's fields are dropped), and their times.

use alloc::vec::Vec;

use protocol::{CompassFrame, CompassWords, GyroCounts, Packet, Saturation};

use super::ProcedureError;

/// One data packet of the sensor, for the fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSample {
    /// Time, s.
    pub t_s: f64,
    /// ADXL345 counts; `None` when the accelerometer was flagged faulty.
    pub accel: Option<[f64; 3]>,
    /// Gyro counts; `None` when a gyro chip was flagged faulty.
    pub gyro: Option<GyroCounts>,
    /// Gyro outputs sent from the 1× output.
    pub saturation: Saturation,
    /// Compass words and the frame the header names (full packets without a compass fault).
    pub compass: Option<(CompassWords, CompassFrame)>,
    /// No fault or saturation flag.
    pub clean: bool,
}

impl CalibrationSample {
    /// The sample of a data packet at `t_s`; `None` for an announce.
    pub fn from_packet(t_s: f64, packet: &Packet) -> Option<CalibrationSample> {
        let (h, accel, gyro, compass) = match packet {
            Packet::Half(p) => (p.header, p.accel, p.gyro, None),
            Packet::Full(p) => (p.header, p.accel, p.gyro, Some(p.compass)),
            Packet::Announce(_) => return None,
        };
        Some(CalibrationSample {
            t_s,
            accel: (!h.faults.accel).then(|| [accel.x, accel.y, accel.z].map(f64::from)),
            gyro: (!(h.faults.gyro_a || h.faults.gyro_b)).then_some(gyro),
            saturation: h.saturation,
            compass: compass
                .filter(|_| !h.faults.compass)
                .map(|w| (w, h.compass_frame)),
            clean: h.faults.none() && h.saturation == Saturation::default(),
        })
    }
}

/// A sensor's samples and its rates.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSeries {
    /// Data samples in time order.
    pub samples: Vec<CalibrationSample>,
    /// Packets per second: from the packet times, else the override, the announced rate, 60.
    pub packet_rate_hz: f64,
    /// The boards' own sample rate, for integrating the gyros (see [`SensorSeries::new`]).
    pub sample_rate_hz: f64,
}

/// The packet rate assumed without times, an override or an announce, Hz.
pub const DEFAULT_RATE_HZ: f64 = 60.0;

impl SensorSeries {
    /// One sensor's packets (arrival time in ns, if known, and the packet), in time order.
    ///
    /// The packet rate comes from their times (or `rate_hz`, the announced rate, 60 Hz); the
    /// sample rate is `rate_hz`, else the announced rate when the times agree with it to 2 %,
    /// else the packet rate. The announced rate is the board's timer (a crystal, tens of ppm);
    /// arrival times carry the bridge's latency, and the packets queued at boot arrive at once,
    /// which put the rate from the times 0.06 % high on the simulated garment, as much again
    /// on the fitted sensitivities. Without times, sample `i` is at `i / rate`.
    pub fn new<'a>(
        packets: impl IntoIterator<Item = (Option<u64>, &'a Packet)>,
        rate_hz: Option<f64>,
    ) -> Result<SensorSeries, ProcedureError> {
        let mut announced = None;
        let mut data: Vec<(Option<u64>, &Packet)> = Vec::new();
        for (t, p) in packets {
            match p {
                Packet::Announce(a) => {
                    announced = announced.or(Some(f64::from(a.announce.sample_rate_hz)));
                }
                _ => data.push((t, p)),
            }
        }
        if data.is_empty() {
            return Err(ProcedureError::NoDataPackets);
        }
        let timed = data.iter().any(|(t, _)| t.is_some_and(|t| t != 0));
        let ns = |i: usize| data[i].0.unwrap_or(0);
        let secs = |t_ns: u64| t_ns as f64 * 1e-9;
        let rate = match rate_hz {
            Some(r) => r,
            None if timed && data.len() > 1 => {
                let span = secs(ns(data.len() - 1).saturating_sub(ns(0)));
                if span > 0.0 {
                    (data.len() - 1) as f64 / span
                } else {
                    announced.unwrap_or(DEFAULT_RATE_HZ)
                }
            }
            None => announced.unwrap_or(DEFAULT_RATE_HZ),
        };
        if !(rate.is_finite() && rate > 0.0) {
            return Err(ProcedureError::BadRate { rate_hz: rate });
        }
        let samples = data
            .iter()
            .enumerate()
            .filter_map(|(i, (_, p))| {
                let t_s = if timed { secs(ns(i)) } else { i as f64 / rate };
                CalibrationSample::from_packet(t_s, p)
            })
            .collect();
        let sample_rate_hz = match (rate_hz, announced) {
            (Some(r), _) => r,
            (None, Some(a)) if a > 0.0 && libm::fabs(rate / a - 1.0) <= 0.02 => a,
            _ => rate,
        };
        Ok(SensorSeries {
            samples,
            packet_rate_hz: rate,
            sample_rate_hz,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{
        AccelCounts, AccelRange, Announce, AnnouncePacket, Faults, FirmwareVersion, FullPacket,
        GyroChip, GyroMode, HalfPacket, Header, SensorId, VrefReading,
    };

    fn header(faults: Faults) -> Header {
        Header {
            sensor: SensorId::new(2).unwrap(),
            compass_frame: CompassFrame::UprightFront,
            faults,
            saturation: Saturation::default(),
            seq: 0,
        }
    }

    fn half(faults: Faults) -> Packet {
        Packet::Half(HalfPacket {
            header: header(faults),
            accel: AccelCounts { x: 1, y: 2, z: 250 },
            gyro: GyroCounts::default(),
        })
    }

    fn announce(rate: u16) -> Packet {
        Packet::Announce(AnnouncePacket {
            header: header(Faults::default()),
            announce: Announce {
                protocol_version: 1,
                firmware: FirmwareVersion::default(),
                sample_rate_hz: rate,
                compass_every: 6,
                accel_range: AccelRange::G16,
                accel_full_resolution: true,
                gyro_mode: GyroMode::default(),
                adc_reference_mv: 3300,
                vref_a: 380,
                vref_b: 380,
                announce_every: 0,
            },
        })
    }

    #[test]
    fn faulted_fields_are_dropped_and_compass_frames_kept() {
        let accel_fault = Faults {
            accel: true,
            ..Faults::default()
        };
        let s = CalibrationSample::from_packet(1.0, &half(accel_fault)).unwrap();
        assert_eq!((s.accel, s.clean), (None, false));
        assert!(s.gyro.is_some());
        let full = Packet::Full(FullPacket {
            header: header(Faults::default()),
            accel: AccelCounts::default(),
            gyro: GyroCounts::default(),
            compass: CompassWords {
                heading: 10,
                pitch: 20,
                roll: 30,
            },
            vref: VrefReading {
                chip: GyroChip::A,
                counts: 380,
            },
        });
        let s = CalibrationSample::from_packet(0.0, &full).unwrap();
        assert_eq!(s.compass.unwrap().1, CompassFrame::UprightFront);
        assert!(s.clean);
        assert_eq!(CalibrationSample::from_packet(0.0, &announce(60)), None);
    }

    #[test]
    fn rates_from_times_announce_or_override() {
        let (a, h) = (announce(50), half(Faults::default()));
        // Timed at 49.5 Hz: the announced 50 Hz is within 2 %, so it integrates the gyros.
        let mut timed = vec![(Some(5), &a)];
        let dt = (1e9 / 49.5) as u64;
        timed.extend((0..100u64).map(|i| (Some(1_000 + i * dt), &h)));
        let s = SensorSeries::new(timed.iter().copied(), None).unwrap();
        assert_eq!(s.samples.len(), 100);
        assert!(
            (s.packet_rate_hz - 49.5).abs() < 1e-3,
            "{}",
            s.packet_rate_hz
        );
        assert_eq!(s.sample_rate_hz, 50.0);
        assert!((s.samples[1].t_s - s.samples[0].t_s - 1.0 / 49.5).abs() < 1e-6);
        // Without times: the announced rate places the samples.
        let untimed: Vec<(Option<u64>, &Packet)> = core::iter::once((None, &a))
            .chain((0..10).map(|_| (None, &h)))
            .collect();
        let s = SensorSeries::new(untimed.iter().copied(), None).unwrap();
        assert_eq!((s.packet_rate_hz, s.sample_rate_hz), (50.0, 50.0));
        assert_eq!(s.samples[3].t_s, 3.0 / 50.0);
        // An override wins; nonsense is refused; announces alone are no data.
        let s = SensorSeries::new(untimed.iter().copied(), Some(30.0)).unwrap();
        assert_eq!((s.packet_rate_hz, s.sample_rate_hz), (30.0, 30.0));
        assert_eq!(
            SensorSeries::new(untimed.iter().copied(), Some(0.0)),
            Err(ProcedureError::BadRate { rate_hz: 0.0 })
        );
        assert_eq!(
            SensorSeries::new([(None, &a)], None),
            Err(ProcedureError::NoDataPackets)
        );
    }
}
