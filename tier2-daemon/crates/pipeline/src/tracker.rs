//! One sensor's tracker: raw counts → calibrated SI sample → orientation filter → estimate,
//! plus the sensor's health (rate, loss, faults, compass frame).

use fusion::body::Segment;
use fusion::calibration::SensorCalibration;
use fusion::{FramedAngles, OrientationEstimator};
use nalgebra::UnitQuaternion;
use protocol::{CompassFrame, Faults, Packet, SensorId};

use crate::config::SensorPlacement;

/// One orientation estimate leaving a tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Sample time, ns (the sensor's tick clock mapped to the pipeline's time base).
    pub t_ns: u64,
    /// Board.
    pub sensor: SensorId,
    /// Segment it is on.
    pub segment: Segment,
    /// Board orientation, board FLU → ENU.
    pub board: UnitQuaternion<f32>,
    /// Segment orientation, segment frame → ENU (board orientation with the mounting undone).
    pub segment_orientation: UnitQuaternion<f32>,
    /// The filter's angles and their frame.
    pub angles: FramedAngles,
    /// The segment's limb vector (segment x in ENU).
    pub limb: [f32; 3],
    /// The calibrated sample the filter took (`None` when the gyro chip was faulty): gyro and
    /// accelerometer for the joint estimators of `fusion::body::heading`.
    pub sample: Option<fusion::ImuSample>,
}

/// What a tracker knows about its sensor's link and devices.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Health {
    /// Data packets taken.
    pub packets: u64,
    /// Data packets missing from sequence gaps.
    pub lost: u64,
    /// Packets repeating the previous sequence number (ignored).
    pub duplicates: u64,
    /// Samples the filter refused (non-finite or out-of-range values).
    pub refused: u64,
    /// Packets without gyro rates (a gyro chip faulty), skipped by the filter.
    pub gyro_gaps: u64,
    /// Faults of the latest packet.
    pub faults: Faults,
    /// Compass frame of the latest packet.
    pub frame: CompassFrame,
    /// Data packets per second, smoothed over about a second of arrivals.
    pub rate_hz: f64,
    /// Sample rate the sensor announced, if it has.
    pub announced_rate_hz: Option<u16>,
    /// Announces received.
    pub announces: u64,
}

/// One sensor's tracker.
pub struct Tracker {
    placement: SensorPlacement,
    calibration: SensorCalibration,
    estimator: Box<dyn OrientationEstimator + Send>,
    period_s: f64,
    last_seq: Option<u8>,
    ticks: u64,
    t0_ns: u64,
    last_arrival_ns: Option<u64>,
    last_accel: [f32; 3],
    health: Health,
}

/// Re-anchor the tick clock when it disagrees with arrival times by more than this (a reboot,
/// a long outage, or a sender clock off by more than the link can explain).
const REANCHOR_NS: u64 = 1_000_000_000;

/// How fast the delay floor may rise, as a fraction of elapsed tick time (200 ppm: above any
/// crystal's error, far below a change in queueing).
const ANCHOR_RISE: f64 = 200e-6;

impl Tracker {
    /// A tracker for `placement`, assuming `sample_rate_hz` until the sensor announces its own.
    pub fn new(
        placement: SensorPlacement,
        calibration: SensorCalibration,
        estimator: Box<dyn OrientationEstimator + Send>,
        sample_rate_hz: f64,
    ) -> Tracker {
        Tracker {
            placement,
            calibration,
            estimator,
            period_s: 1.0 / sample_rate_hz,
            last_seq: None,
            ticks: 0,
            t0_ns: 0,
            last_arrival_ns: None,
            last_accel: [0.0, 0.0, fusion::calibration::STANDARD_GRAVITY as f32],
            health: Health::default(),
        }
    }

    /// The sensor's health.
    pub fn health(&self) -> &Health {
        &self.health
    }

    /// Where the sensor is.
    pub fn placement(&self) -> &SensorPlacement {
        &self.placement
    }

    /// Use a new board-to-segment rotation from the next estimate on (a re-taken N-pose).
    pub fn set_board_to_segment(&mut self, q: nalgebra::UnitQuaternion<f32>) {
        self.placement.board_to_segment = q;
    }

    /// Name of the running filter.
    pub fn filter_name(&self) -> &'static str {
        self.estimator.name()
    }

    /// Take one packet that arrived at `arrival_ns`; data packets yield an estimate.
    pub fn on_packet(&mut self, arrival_ns: u64, packet: &Packet) -> Option<Estimate> {
        let header = packet.header();
        self.health.faults = header.faults;
        self.health.frame = header.compass_frame;
        match packet {
            Packet::Announce(a) => {
                self.health.announces += 1;
                let rate = a.announce.sample_rate_hz;
                if rate > 0 {
                    self.period_s = 1.0 / f64::from(rate);
                    self.health.announced_rate_hz = Some(rate);
                }
                // The announce names the next data packet's number (SPEC.md).
                self.last_seq = Some(header.seq.wrapping_sub(1));
                return None;
            }
            Packet::Half(_) | Packet::Full(_) => {}
        }

        // dt from the sequence step (SPEC.md): lost packets stretch it.
        let step = match self.last_seq {
            None => 1,
            Some(last) => match header.seq.wrapping_sub(last) {
                0 => {
                    self.health.duplicates += 1;
                    return None;
                }
                n => n,
            },
        };
        if self.last_seq.is_some() {
            self.health.lost += self.unwrapped_step(step, arrival_ns) - 1;
        }
        self.last_seq = Some(header.seq);
        self.health.packets += 1;
        self.track_rate(arrival_ns);
        let dt = self.period_s * f64::from(step);
        self.ticks += u64::from(step);
        let t_ns = self.sample_time(arrival_ns);

        let mut taken = None;
        match self.calibration.imu_sample(packet, dt as f32) {
            Ok(mut sample) => {
                // A faulty accelerometer reads NaN: hold its last good value for the filters
                // that use it.
                if sample.accel.iter().all(|a| a.is_finite()) {
                    self.last_accel = sample.accel;
                } else {
                    sample.accel = self.last_accel;
                }
                if self.estimator.update(&sample).is_err() {
                    self.health.refused += 1;
                } else {
                    taken = Some(sample);
                }
            }
            // A faulty gyro chip: no rates this tick, the state holds.
            Err(_) => self.health.gyro_gaps += 1,
        }
        let board = self.estimator.orientation();
        let segment_orientation =
            fusion::body::alignment::segment_orientation(&board, &self.placement.board_to_segment);
        let limb = segment_orientation * nalgebra::Vector3::x();
        Some(Estimate {
            t_ns,
            sensor: header.sensor,
            segment: self.placement.segment,
            board,
            segment_orientation,
            angles: self.estimator.heading_pitch_roll(),
            limb: [limb.x, limb.y, limb.z],
            sample: taken,
        })
    }

    /// The tick clock mapped onto arrival times. A packet arrives some time after its sample
    /// (its I²C write, the bridge's queue, the UART); the anchor follows the *least* delay seen
    /// — the floor of arrival − tick time — so queueing behind other sensors' frames does not
    /// make samples look late. The floor may rise by [`ANCHOR_RISE`] of elapsed tick time (a
    /// sensor oscillator slower than the host's, crystals are ±30 ppm), and the clock is
    /// re-anchored outright when the two disagree by more than [`REANCHOR_NS`].
    fn sample_time(&mut self, arrival_ns: u64) -> u64 {
        let offset = |ticks: u64| (ticks as f64 * self.period_s * 1e9) as u64;
        let candidate = arrival_ns.saturating_sub(offset(self.ticks));
        if self.health.packets == 1 {
            self.t0_ns = candidate;
        } else {
            let rise = (self.period_s * 1e9 * ANCHOR_RISE) as u64;
            self.t0_ns = candidate.min(self.t0_ns + rise.max(1));
        }
        let t = self.t0_ns + offset(self.ticks);
        if t.abs_diff(arrival_ns) > REANCHOR_NS {
            self.t0_ns = candidate;
            return arrival_ns;
        }
        t
    }

    /// The sequence step with the whole wraps of the 8-bit counter that the arrival gap since
    /// the previous data packet implies: an outage of more than 256 packets (4.3 s at 60 Hz)
    /// would otherwise count as at most 255 lost (issue 15: 131 counted for a 28-s gap).
    fn unwrapped_step(&self, step: u8, arrival_ns: u64) -> u64 {
        let Some(last) = self.last_arrival_ns else {
            return u64::from(step);
        };
        let ticks = arrival_ns.saturating_sub(last) as f64 * 1e-9 / self.period_s;
        let wraps = ((ticks - f64::from(step)) / 256.0).round().max(0.0);
        u64::from(step) + 256 * wraps as u64
    }

    fn track_rate(&mut self, arrival_ns: u64) {
        // A leaky packet counter with a 1 s time constant: r ← r·(1 − Δt) + 1 settles at
        // 1/Δt for evenly spaced packets and reads bursts as bursts.
        match self.last_arrival_ns {
            None => self.health.rate_hz = 1.0 / self.period_s,
            Some(last) => {
                let gap = (arrival_ns.saturating_sub(last) as f64 * 1e-9).min(1.0);
                self.health.rate_hz = self.health.rate_hz * (1.0 - gap) + 1.0;
            }
        }
        self.last_arrival_ns = Some(arrival_ns);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{AccelCounts, CompassFrame, Faults, GyroCounts, HalfPacket, Header, Saturation};

    #[test]
    fn a_long_outage_is_counted_by_time_not_modulo_256() {
        let config = crate::config::SuitConfig::default();
        let placement = config.sensors[0];
        let calibration = config.calibration.get_or_datasheet(placement.id);
        let mut tracker = Tracker::new(
            placement,
            calibration,
            config.filter.build_for(&calibration),
            60.0,
        );
        let packet = |seq: u8| {
            Packet::Half(HalfPacket {
                header: Header {
                    sensor: placement.id,
                    compass_frame: CompassFrame::Level,
                    faults: Faults::default(),
                    saturation: Saturation::default(),
                    seq,
                },
                accel: AccelCounts { x: 0, y: 0, z: 256 },
                gyro: GyroCounts {
                    a_x: 380,
                    a_z: 380,
                    b_y: 380,
                    b_z: 380,
                },
            })
        };
        let period = 1e9 / 60.0;
        for k in 0..10u64 {
            tracker.on_packet((k as f64 * period) as u64, &packet(k as u8));
        }
        // 28 s without packets (1,680 lost), then the stream resumes where its counter is.
        let resume = 10 + 1680u64;
        for k in resume..resume + 10 {
            tracker.on_packet((k as f64 * period) as u64, &packet(k as u8));
        }
        let lost = tracker.health().lost;
        assert_eq!(lost, 1680, "the modulo-256 count would be {}", 1680 % 256);
        // Ordinary single losses still count one each.
        let before = tracker.health().lost;
        let k = resume + 11;
        tracker.on_packet((k as f64 * period) as u64, &packet(k as u8));
        assert_eq!(tracker.health().lost - before, 1);
    }
}
