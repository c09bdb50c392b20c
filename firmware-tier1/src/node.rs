//! The Tier-1 node loop (thesis sec. 4.1, 4.2): once per tick read the accelerometer and the
//! gyros, every Nth tick also the compass, build a half or full packet and write it to the
//! Tier-2 bridge as one I²C transfer on the shared multi-master link.
//!
//! The board owns the timer: it calls [`Node::tick`] once per period (30 or 60 Hz). Everything
//! a tick does is bounded so it ends before the next one:
//!
//! - device work is fixed: one ADXL345 burst, ten conversions, on compass ticks one HMC6343
//!   post (1 ms) — or, for a compass being recovered, its 10 ms presence check instead — and
//!   on the one tick that ends a hard-iron calibration a one-byte command on top, not waited
//!   for (see below);
//! - arbitration losses on the link are retried after a randomised, growing backoff
//!   ([`Backoff`]) only while the time spent in the tick so far (read from the board's
//!   [`Clock`]: it includes waits for a busy bus, which no estimate could know) plus the next
//!   wait and a worst-case transfer stays inside [`Backoff::budget_percent`] of the period;
//!   otherwise the packet is dropped, its sequence number is not reused, and the daemon counts
//!   the gap.
//!
//! ## Compass frame switching
//! The thesis reads the compass level and switches to upright front when |pitch| > 60° (sec.
//! 3.1.3). In upright front the words are the angles of a virtual board whose up axis is the
//! board's −x (docs/frames.md), so the board's own pitch P follows from
//! `sin |P| = |cos(pitch_v) · cos(roll_v)|`. The node switches back to level when
//! |P| < [`LEVEL_BELOW_DECIDEG`] (50°): 10° of hysteresis, five times the part's 2° pitch
//! error, so a limb held near 60° does not toggle the frame at every compass reading.
//!
//! ## Faults
//! A device error sets that device's bit in [`protocol::Faults`]; its fields keep the last good
//! value, the other devices are read and the packet goes out. A faulty device is re-initialised
//! on each later tick it would be read on (the accelerometer every tick, the compass on compass
//! ticks, the gyros need no set-up), and the bit clears on the first good reading.
//!
//! ## Hard-iron calibration
//! With [`NodeConfig::hard_iron_calibration_ms`] set, the node runs the HMC6343's user
//! calibration (thesis sec. 3.4.3: the wearer turns the board steadily twice; SENSORS.md): it
//! sends 0x71 at boot once the compass is up (inside [`Node::start`], 1 ms), keeps ticking as
//! usual — packets, compass readings and frame switches go on — and sends 0x7E once, right
//! after the compass reading of the first compass tick at least that long later on the node's
//! [`Clock`] (time is summed tick by tick, so the clock's 71-minute wrap does not matter).
//! That tick costs one more one-byte write (two bytes with the address: 0.2 ms at 100 kHz) and
//! does not wait for it: the part's 50 ms of storing the offsets overlap the gap to the next
//! compass tick, at least 100 ms as [`NodeConfig::validate`] keeps the compass at 10 Hz or
//! less. It is never a recovery tick (a fault ends the calibration), so the worst-case tick is
//! unchanged.
//!
//! Any compass fault while calibrating (a failed post, orientation or exit command) abandons
//! the calibration and 0x7E is never sent: the node cannot tell a missed transfer from a part
//! that reset and started its sweep over, and a half sweep must not overwrite the offsets in
//! its EEPROM. A part that only missed a transfer stays in calibration mode until its next
//! reset; it keeps answering posts, and its stored offsets change only on 0x7E. A compass
//! absent at boot is not calibrated.
//!
//! No heap: a frame is encoded into a [`protocol::MAX_FRAME_LEN`] buffer on the stack.

mod backoff;
mod compass_frame;
mod config;
mod report;

pub use backoff::Backoff;
use backoff::Jitter;
pub use compass_frame::{
    board_pitch_decideg, frame_of, next_orientation, LEVEL_BELOW_DECIDEG, UPRIGHT_ABOVE_DECIDEG,
};
pub use config::{
    ConfigError, NodeConfig, SampleRate, DEFAULT_BRIDGE_ADDRESS, FIRMWARE_VERSION,
    MAX_BACKOFF_EXPONENT, MAX_COMPASS_HZ,
};
pub use report::{Delivery, NodeStats, TickReport};

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{Error as _, ErrorKind, I2c};
use protocol::{
    AccelCounts, AccelRange, Announce, AnnouncePacket, CompassFrame, CompassWords, Faults,
    FullPacket, GyroChip, GyroCounts, GyroMode, HalfPacket, Header, Packet, Saturation,
    VrefReading, MAX_FRAME_LEN, PROTOCOL_VERSION,
};

use crate::adc::GyroAdc;
use crate::adxl345::{self, Adxl345};
use crate::hmc6343::Hmc6343;
use crate::lpr530al::{self, Chip, ChipReading, Lpr530alPair, OutputSelect};
use crate::time::Clock;

/// The per-device state a packet is built from.
#[derive(Debug, Clone, Copy, Default)]
struct Readings {
    accel: AccelCounts,
    chip_a: ChipReading,
    chip_b: ChipReading,
    compass: CompassWords,
}

/// A hard-iron calibration in progress: node-clock time spent in it so far, summed per tick
/// (the clock wraps after 71 minutes, the setting does not), and the reading last added.
#[derive(Debug, Clone, Copy)]
struct HardIronRun {
    elapsed_us: u64,
    last_us: u32,
}

/// One Tier-1 board: its three drivers, the Tier-2 link, a delay and a clock.
///
/// `AI` and `CI` are the accelerometer's and the compass's handles on the local bus (two
/// `embedded-hal-bus` devices on one bus, or two buses); `L` is the Tier-2 link; `T` tells
/// the time, for the tick's budget.
pub struct Node<AI, CI, G, L, D, T> {
    config: NodeConfig,
    accel: Adxl345<AI>,
    compass: Hmc6343<CI>,
    gyros: Lpr530alPair<G>,
    link: L,
    delay: D,
    clock: T,
    /// Clock reading at the start of the current tick.
    tick_start_us: u32,
    started: bool,
    /// Data packets built since boot; its low byte is the sequence number.
    count: u32,
    faults: Faults,
    readings: Readings,
    /// Which chip's Vref the next full packet carries.
    next_vref: GyroChip,
    jitter: Jitter,
    stats: NodeStats,
    /// `Some` while the compass is in user calibration.
    hard_iron: Option<HardIronRun>,
}

/// Clamp into the 13-bit accelerometer slot: a corrupted read must not stop the packet.
fn clamp_accel(v: i16) -> i16 {
    v.clamp(-4096, 4095)
}

impl<AI, CI, G, L, D, T> Node<AI, CI, G, L, D, T>
where
    AI: I2c,
    CI: I2c,
    G: GyroAdc,
    L: I2c,
    D: DelayNs,
    T: Clock,
{
    /// A node over these buses. Nothing is sent until the first [`Node::tick`] (or
    /// [`Node::start`]).
    pub fn new(
        config: NodeConfig,
        accel_bus: AI,
        compass_bus: CI,
        adc: G,
        link: L,
        delay: D,
        clock: T,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Node {
            accel: Adxl345::new(accel_bus, config.accel_address, config.accel),
            compass: Hmc6343::new(compass_bus, config.compass),
            gyros: Lpr530alPair::new(adc, config.gyro),
            link,
            delay,
            clock,
            tick_start_us: 0,
            started: false,
            count: 0,
            faults: Faults::default(),
            readings: Readings::default(),
            next_vref: GyroChip::A,
            jitter: Jitter::new(config.sensor),
            stats: NodeStats::default(),
            hard_iron: None,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NodeConfig {
        &self.config
    }

    /// Counters since boot.
    pub fn stats(&self) -> &NodeStats {
        &self.stats
    }

    /// Devices faulty now.
    pub fn faults(&self) -> Faults {
        self.faults
    }

    /// Whether the compass is in its hard-iron user calibration now (module docs): from boot
    /// until the exit command, or until a compass fault abandoned it.
    pub fn hard_iron_calibrating(&self) -> bool {
        self.hard_iron.is_some()
    }

    /// The frame the compass is in now.
    pub fn compass_frame(&self) -> CompassFrame {
        frame_of(self.compass.orientation())
    }

    /// The Tier-2 link (tests inspect a simulated bus through it).
    pub fn link(&self) -> &L {
        &self.link
    }

    /// Take the node apart: accelerometer bus, compass bus, ADC, link, delay, clock.
    pub fn release(self) -> (AI, CI, G, L, D, T) {
        (
            self.accel.release(),
            self.compass.release(),
            self.gyros.release(),
            self.link,
            self.delay,
            self.clock,
        )
    }

    /// Boot: initialise the devices (a failing one is flagged, the others go on), enter the
    /// compass's hard-iron calibration if configured, read the gyro references and send the
    /// announce. Returns the announce's fate. Called by the first `tick` if the board did not;
    /// may take longer than a tick (the compass EEPROM check).
    pub fn start(&mut self) -> Delivery {
        self.started = true;
        // A second boot starts any calibration over: the old sweep's exit must not follow it.
        self.hard_iron = None;
        self.faults.accel = self.accel.init().is_err();
        self.faults.compass = self.compass.init(&mut self.delay).is_err();
        if self.faults.accel {
            self.stats.device_faults += 1;
        }
        if self.faults.compass {
            self.stats.device_faults += 1;
        } else {
            // Pick the frame before the first full packet: a limb hanging down (|pitch| ≈ 90°)
            // would otherwise send its first words from the level frame at gimbal lock.
            self.choose_frame_at_boot();
            if !self.faults.compass && self.config.hard_iron_calibration_ms != 0 {
                self.enter_hard_iron_calibration();
            }
        }
        self.read_gyros();
        // Boot has no tick to stay inside: the announce gets a budget of its own.
        self.tick_start_us = self.clock.now_us();
        self.send_announce()
    }

    /// One tick: read, build, send. Call once per [`SampleRate::period_us`], right after the
    /// board's timer fires.
    pub fn tick(&mut self) -> TickReport {
        let boot_announce = if self.started {
            None
        } else {
            Some(self.start())
        };
        self.tick_start_us = self.clock.now_us();
        if let Some(run) = &mut self.hard_iron {
            run.elapsed_us += u64::from(self.tick_start_us.wrapping_sub(run.last_us));
            run.last_us = self.tick_start_us;
        }

        // Accelerometer: re-initialise first if it was lost.
        if self.faults.accel && self.accel.init().is_ok() {
            self.stats.recoveries += 1;
            self.faults.accel = false;
        }
        if !self.faults.accel {
            match self.accel.read_raw() {
                Ok(raw) => {
                    self.readings.accel = AccelCounts {
                        x: clamp_accel(raw.x),
                        y: clamp_accel(raw.y),
                        z: clamp_accel(raw.z),
                    };
                }
                Err(_) => self.fault_accel(),
            }
        }

        self.read_gyros();

        let full = self.count % u32::from(self.config.compass_every) == 0;
        let words_frame = self.compass_frame();
        if full {
            self.read_compass();
        }

        // The announce goes first so its `seq` names the data packet that follows.
        let announce_every = u32::from(self.config.announce_every);
        let announce = if boot_announce.is_some() {
            boot_announce
        } else if announce_every != 0
            && self.count % announce_every == self.config.announce_phase()
            && self.count != 0
        {
            Some(self.send_announce())
        } else {
            None
        };

        let header = self.header(if full {
            words_frame
        } else {
            self.compass_frame()
        });
        let packet = if full {
            let vref = match self.next_vref {
                GyroChip::A => VrefReading {
                    chip: GyroChip::A,
                    counts: self.readings.chip_a.vref,
                },
                GyroChip::B => VrefReading {
                    chip: GyroChip::B,
                    counts: self.readings.chip_b.vref,
                },
            };
            self.next_vref = match self.next_vref {
                GyroChip::A => GyroChip::B,
                GyroChip::B => GyroChip::A,
            };
            Packet::Full(FullPacket {
                header,
                accel: self.readings.accel,
                gyro: self.gyro_counts(),
                compass: self.readings.compass,
                vref,
            })
        } else {
            Packet::Half(HalfPacket {
                header,
                accel: self.readings.accel,
                gyro: self.gyro_counts(),
            })
        };
        let delivery = self.send_packet(&packet);

        self.count = self.count.wrapping_add(1);
        self.stats.data_packets = self.stats.data_packets.wrapping_add(1);
        if delivery.sent() {
            self.stats.delivered += 1;
        }
        let busy_us = self.elapsed_us();
        self.stats.max_busy_us = self.stats.max_busy_us.max(busy_us);
        TickReport {
            seq: header.seq,
            kind: packet.kind(),
            delivery,
            announce,
            faults: header.faults,
            compass_frame: header.compass_frame,
            saturation: header.saturation,
            busy_us,
        }
    }

    /// Microseconds since the tick started (the clock wraps; the difference does not care).
    fn elapsed_us(&mut self) -> u32 {
        self.clock.now_us().wrapping_sub(self.tick_start_us)
    }

    fn budget_us(&self) -> u32 {
        self.config.sample_rate.period_us() / 100 * u32::from(self.config.backoff.budget_percent)
    }

    fn fault_accel(&mut self) {
        if !self.faults.accel {
            self.stats.device_faults += 1;
        }
        self.faults.accel = true;
    }

    fn read_gyros(&mut self) {
        for chip in [Chip::A, Chip::B] {
            let result = self.gyros.read_chip(chip);
            let (fault, reading) = match chip {
                Chip::A => (&mut self.faults.gyro_a, &mut self.readings.chip_a),
                Chip::B => (&mut self.faults.gyro_b, &mut self.readings.chip_b),
            };
            match result {
                Ok(r) => {
                    if *fault {
                        self.stats.recoveries += 1;
                    }
                    *fault = false;
                    *reading = r;
                }
                Err(lpr530al::Error::Adc(_)) | Err(lpr530al::Error::OutOfRange(_)) => {
                    if !*fault {
                        self.stats.device_faults += 1;
                    }
                    *fault = true;
                    // The saturation bits describe the counts sent, which stay the last good.
                }
            }
        }
    }

    /// The compass failed: flag it and abandon a hard-iron calibration in progress (module
    /// docs: no exit command after a fault).
    fn fault_compass(&mut self) {
        if !self.faults.compass {
            self.stats.device_faults += 1;
        }
        self.faults.compass = true;
        self.hard_iron = None;
    }

    fn enter_hard_iron_calibration(&mut self) {
        match self.compass.enter_user_calibration(&mut self.delay) {
            Ok(()) => {
                self.hard_iron = Some(HardIronRun {
                    elapsed_us: 0,
                    last_us: self.clock.now_us(),
                })
            }
            Err(_) => self.fault_compass(),
        }
    }

    /// On a compass tick after a good reading: send the exit once the calibration's time is up.
    /// Not waited for: the next compass transaction is a whole compass period (≥ 100 ms) away,
    /// longer than the part's 50 ms (module docs).
    fn finish_hard_iron_calibration(&mut self) {
        let Some(run) = self.hard_iron else {
            return;
        };
        if run.elapsed_us < u64::from(self.config.hard_iron_calibration_ms) * 1_000 {
            return;
        }
        // Exactly once: a failed exit is a compass fault like any other, not retried.
        self.hard_iron = None;
        if self.compass.send_exit_user_calibration().is_err() {
            self.fault_compass();
        }
    }

    /// Compass tick: recover the part if it was lost, post heading, then decide the frame
    /// for the following readings (and end a hard-iron calibration whose time is up).
    fn read_compass(&mut self) {
        let delay = &mut self.delay;
        if self.faults.compass {
            // Only the presence check and the orientation: the rate lives in EEPROM and was
            // made sure of at boot, and a full init would not fit the tick.
            if self.compass.recover(delay).is_err() {
                return;
            }
            self.stats.recoveries += 1;
            self.faults.compass = false;
        }
        let heading = match self.compass.read_heading(delay) {
            Ok(h) => h,
            Err(_) => {
                self.fault_compass();
                return;
            }
        };
        self.readings.compass = CompassWords {
            heading: heading.heading,
            pitch: heading.pitch,
            roll: heading.roll,
        };
        let current = self.compass.orientation();
        let wanted = next_orientation(current, &heading);
        if wanted != current {
            if self.compass.set_orientation(wanted, delay).is_ok() {
                self.stats.frame_switches += 1;
            } else {
                self.fault_compass();
                return;
            }
        }
        self.finish_hard_iron_calibration();
    }

    fn choose_frame_at_boot(&mut self) {
        let heading = match self.compass.read_heading(&mut self.delay) {
            Ok(h) => h,
            Err(_) => {
                self.fault_compass();
                return;
            }
        };
        let wanted = next_orientation(self.compass.orientation(), &heading);
        if wanted != self.compass.orientation() {
            if self
                .compass
                .set_orientation(wanted, &mut self.delay)
                .is_ok()
            {
                self.stats.frame_switches += 1;
            } else {
                self.fault_compass();
            }
        }
    }

    fn header(&self, compass_frame: CompassFrame) -> Header {
        let (a, b) = (&self.readings.chip_a, &self.readings.chip_b);
        Header {
            sensor: self.config.sensor,
            compass_frame,
            faults: self.faults,
            saturation: Saturation {
                a_x: a.first_saturated,
                a_z: a.second_saturated,
                b_y: b.first_saturated,
                b_z: b.second_saturated,
            },
            seq: self.count as u8,
        }
    }

    fn gyro_counts(&self) -> GyroCounts {
        GyroCounts {
            a_x: self.readings.chip_a.first,
            a_z: self.readings.chip_a.second,
            b_y: self.readings.chip_b.first,
            b_z: self.readings.chip_b.second,
        }
    }

    fn announce_packet(&self) -> Packet {
        let c = &self.config;
        Packet::Announce(AnnouncePacket {
            header: self.header(self.compass_frame()),
            announce: Announce {
                protocol_version: PROTOCOL_VERSION,
                firmware: FIRMWARE_VERSION,
                sample_rate_hz: c.sample_rate.hz(),
                compass_every: c.compass_every,
                accel_range: match c.accel.range {
                    adxl345::Range::G2 => AccelRange::G2,
                    adxl345::Range::G4 => AccelRange::G4,
                    adxl345::Range::G8 => AccelRange::G8,
                    adxl345::Range::G16 => AccelRange::G16,
                },
                accel_full_resolution: c.accel.full_resolution,
                gyro_mode: match c.gyro.select {
                    OutputSelect::Amplified4xWith1xFallback => GyroMode::Amplified4xWith1xFallback,
                    OutputSelect::Amplified4x => GyroMode::Amplified4x,
                    OutputSelect::Normal1x => GyroMode::Normal1x,
                },
                adc_reference_mv: c.gyro.adc_reference_mv,
                vref_a: self.readings.chip_a.vref,
                vref_b: self.readings.chip_b.vref,
                announce_every: c.announce_every,
            },
        })
    }

    /// Send an announce inside the current tick's budget.
    fn send_announce(&mut self) -> Delivery {
        let packet = self.announce_packet();
        let delivery = self.send_packet(&packet);
        if delivery.sent() {
            self.stats.announces += 1;
        }
        delivery
    }

    /// Encode and write one frame, retrying arbitration losses inside the tick's budget.
    fn send_packet(&mut self, packet: &Packet) -> Delivery {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let frame = match protocol::encode(packet, &mut buf) {
            Ok(f) => f,
            // Every field was range-checked or clamped above, so this cannot happen; if it
            // did, the packet is lost like one the bridge refused, and the node carries on.
            Err(_) => {
                self.stats.dropped_link_error += 1;
                return Delivery::LinkError(ErrorKind::Other);
            }
        };
        let backoff = self.config.backoff;
        let budget = self.budget_us();
        let mut attempts = 0u8;
        loop {
            attempts += 1;
            match self.link.write(self.config.bridge_address, frame) {
                Ok(()) => return Delivery::Sent { attempts },
                Err(e) if e.kind() == ErrorKind::ArbitrationLoss => {
                    let exponent = u32::from(attempts.min(backoff.max_exponent));
                    let slots = 1 + self.jitter.next() % (1u32 << exponent);
                    let wait = slots.saturating_mul(backoff.slot_us);
                    let finish = self
                        .elapsed_us()
                        .saturating_add(wait)
                        .saturating_add(backoff.frame_time_us);
                    if attempts >= backoff.max_attempts || finish > budget {
                        self.stats.dropped_out_of_time += 1;
                        return Delivery::OutOfTime { attempts };
                    }
                    self.stats.retries += 1;
                    self.delay.delay_us(wait);
                }
                Err(e) => {
                    self.stats.dropped_link_error += 1;
                    return Delivery::LinkError(e.kind());
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
