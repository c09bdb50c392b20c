//! A stand-in Tier-1 node for benches and link tests until the firmware's `Node` plugs in: it
//! drives the simulated parts through the same embedded-hal traits a real driver would (ADXL345
//! register reads, ADC conversions, HMC6343 post/wait/read) and writes one frame per tick to the
//! bridge, retrying after arbitration loss.
//!
//! Its frame format is private to this module and is **not** the protocol crate's:
//! `A5 id seq kind len payload… xor`, where kind 1 = accel + gyro (14 payload bytes), kind 2 =
//! accel + gyro + compass (20 bytes), and xor is the XOR of all earlier bytes.

use crate::adxl345;
use crate::hmc6343;
use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{Error as _, ErrorKind, I2c};
use firmware_tier1::adc::{GyroAdc, GyroChannel};

/// Longest frame the emitter builds, bytes.
pub const MAX_FRAME: usize = 26;

/// Counters of one emitter.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EmitterStats {
    /// Frames the bridge acknowledged.
    pub frames_sent: u64,
    /// Bytes in those frames.
    pub bytes_sent: u64,
    /// Arbitration losses seen.
    pub arbitration_losses: u64,
    /// Frames given up after [`FrameEmitter::MAX_ATTEMPTS`] losses or a NACK.
    pub frames_dropped: u64,
    /// Sensor reads that failed.
    pub sensor_errors: u64,
}

/// The stand-in node.
#[derive(Debug)]
pub struct FrameEmitter<S, A, L, D> {
    id: u8,
    sensors: S,
    adc: A,
    link: L,
    delay: D,
    bridge: u8,
    compass_every: u32,
    tick: u32,
    seq: u8,
    initialised: bool,
    /// Counters.
    pub stats: EmitterStats,
    last_frame: [u8; MAX_FRAME],
    last_len: usize,
}

impl<S: I2c, A: GyroAdc, L: I2c, D: DelayNs> FrameEmitter<S, A, L, D> {
    /// Attempts per frame before it is dropped.
    pub const MAX_ATTEMPTS: u32 = 8;

    /// An emitter with board id `id`, writing to `bridge`, reading the compass every
    /// `compass_every` ticks (6 at 60 Hz gives the compass's 10 Hz).
    pub fn new(
        id: u8,
        sensors: S,
        adc: A,
        link: L,
        delay: D,
        bridge: u8,
        compass_every: u32,
    ) -> Self {
        FrameEmitter {
            id,
            sensors,
            adc,
            link,
            delay,
            bridge,
            compass_every: compass_every.max(1),
            tick: 0,
            seq: 0,
            initialised: false,
            stats: EmitterStats::default(),
            last_frame: [0; MAX_FRAME],
            last_len: 0,
        }
    }

    /// The last frame written (acknowledged or not).
    pub fn last_frame(&self) -> &[u8] {
        &self.last_frame[..self.last_len]
    }

    fn init(&mut self) -> Result<(), S::Error> {
        let a = adxl345::ADDRESS;
        // ±16 g full resolution, 100 Hz, then Measure.
        self.sensors.write(a, &[adxl345::reg::DATA_FORMAT, 0x0B])?;
        self.sensors.write(a, &[adxl345::reg::BW_RATE, 0x0A])?;
        self.sensors.write(a, &[adxl345::reg::POWER_CTL, 0x08])?;
        // 10 Hz compass: OP mode 2 = 2, then reset so the part reads it.
        self.sensors.write(
            hmc6343::ADDRESS,
            &[hmc6343::cmd::EEPROM_WRITE, hmc6343::ee::OP_MODE2, 0x02],
        )?;
        self.delay.delay_ms(10);
        self.sensors
            .write(hmc6343::ADDRESS, &[hmc6343::cmd::RESET])?;
        self.delay.delay_ms(500);
        Ok(())
    }

    /// One tick: sample, frame, send.
    pub fn tick(&mut self) {
        if !self.initialised {
            if self.init().is_err() {
                self.stats.sensor_errors += 1;
            }
            self.initialised = true;
        }
        let mut frame = [0u8; MAX_FRAME];
        let full = self.tick % self.compass_every == 0;
        self.tick = self.tick.wrapping_add(1);
        frame[0] = 0xA5;
        frame[1] = self.id;
        frame[2] = self.seq;
        frame[3] = if full { 2 } else { 1 };
        let mut n = 5;
        let mut accel = [0u8; 6];
        if self
            .sensors
            .write_read(adxl345::ADDRESS, &[adxl345::reg::DATAX0], &mut accel)
            .is_err()
        {
            self.stats.sensor_errors += 1;
        }
        frame[n..n + 6].copy_from_slice(&accel);
        n += 6;
        for ch in [
            GyroChannel::AX4,
            GyroChannel::AZ4,
            GyroChannel::BY4,
            GyroChannel::BZ4,
        ] {
            let c = match self.adc.read(ch) {
                Ok(c) => c,
                Err(_) => {
                    self.stats.sensor_errors += 1;
                    0
                }
            };
            frame[n..n + 2].copy_from_slice(&c.to_le_bytes());
            n += 2;
        }
        if full {
            let mut words = [0u8; 6];
            let ok = self
                .sensors
                .write(hmc6343::ADDRESS, &[hmc6343::cmd::POST_HEADING])
                .is_ok();
            self.delay.delay_ms(1);
            if !ok || self.sensors.read(hmc6343::ADDRESS, &mut words).is_err() {
                self.stats.sensor_errors += 1;
            }
            frame[n..n + 6].copy_from_slice(&words);
            n += 6;
        }
        frame[4] = (n - 5) as u8;
        frame[n] = frame[..n].iter().fold(0, |a, b| a ^ b);
        n += 1;
        self.last_frame = frame;
        self.last_len = n;
        self.seq = self.seq.wrapping_add(1);
        for attempt in 0..Self::MAX_ATTEMPTS {
            match self.link.write(self.bridge, &frame[..n]) {
                Ok(()) => {
                    self.stats.frames_sent += 1;
                    self.stats.bytes_sent += n as u64;
                    return;
                }
                Err(e) if e.kind() == ErrorKind::ArbitrationLoss => {
                    self.stats.arbitration_losses += 1;
                    // Back off by a board-specific amount so the same two do not collide again.
                    self.delay
                        .delay_us(50 * (self.id as u32 + 1) * (attempt + 1));
                }
                Err(_) => break,
            }
        }
        self.stats.frames_dropped += 1;
    }
}

impl<S: I2c, A: GyroAdc, L: I2c, D: DelayNs> crate::garment::SimNode for FrameEmitter<S, A, L, D> {
    fn tick(&mut self) {
        FrameEmitter::tick(self)
    }
}
