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

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{Error as _, ErrorKind, I2c};
use protocol::{
    AccelCounts, AccelRange, Announce, AnnouncePacket, CompassFrame, CompassWords, Faults,
    FirmwareVersion, FullPacket, GyroChip, GyroCounts, GyroMode, HalfPacket, Header, Packet,
    PacketKind, Saturation, SensorId, VrefReading, MAX_FRAME_LEN, PROTOCOL_VERSION,
};

use crate::adc::GyroAdc;
use crate::adxl345::{self, Adxl345};
use crate::hmc6343::{self, Heading, Hmc6343, Orientation};
use crate::lpr530al::{self, Chip, ChipReading, GyroConfig, Lpr530alPair, OutputSelect};
use crate::time::Clock;

/// Switch to upright front above this |pitch|, tenths of a degree (thesis sec. 3.1.3).
pub const UPRIGHT_ABOVE_DECIDEG: i16 = 600;
/// Switch back to level below this board |pitch|, tenths of a degree (see the module docs).
pub const LEVEL_BELOW_DECIDEG: i16 = 500;
/// Largest [`Backoff::max_exponent`]: 2^16 slots is already far beyond any tick.
pub const MAX_BACKOFF_EXPONENT: u8 = 16;
/// Highest compass rate the HMC6343 gives, Hz (SENSORS.md).
pub const MAX_COMPASS_HZ: u16 = 10;
/// The firmware release this crate is.
pub const FIRMWARE_VERSION: FirmwareVersion = FirmwareVersion {
    major: 0,
    minor: 1,
    patch: 0,
};

/// Packet rate (thesis sec. 4.1: 30 or 60 Hz).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SampleRate {
    /// 30 packets per second.
    Hz30,
    /// 60 packets per second.
    #[default]
    Hz60,
}

impl SampleRate {
    /// Packets per second.
    pub const fn hz(self) -> u16 {
        match self {
            SampleRate::Hz30 => 30,
            SampleRate::Hz60 => 60,
        }
    }

    /// Tick period, µs (rounded down).
    pub const fn period_us(self) -> u32 {
        1_000_000 / self.hz() as u32
    }
}

/// How arbitration losses on the Tier-2 link are retried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Backoff {
    /// Unit of the random wait, µs: about one half-packet transfer at 400 kHz, the time
    /// another master holding the bus needs to finish.
    pub slot_us: u32,
    /// The wait after the k-th loss is 1..=2^min(k, max_exponent) slots, drawn at random.
    pub max_exponent: u8,
    /// Attempts per packet at most.
    pub max_attempts: u8,
    /// Share of the tick period the whole tick may use, percent; the rest is margin for the
    /// board's timer interrupt latency and the loop around `tick`.
    pub budget_percent: u8,
    /// Time one frame may need on the link, µs: a full frame (23 bytes) at 100 kHz is 2.2 ms.
    /// A retry is only started if this much time is left in the budget after its wait.
    pub frame_time_us: u32,
}

impl Default for Backoff {
    fn default() -> Self {
        Backoff {
            slot_us: 400,
            max_exponent: 4,
            max_attempts: 12,
            budget_percent: 75,
            frame_time_us: 2_500,
        }
    }
}

/// Everything a node is configured with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeConfig {
    /// The board's id in every header.
    pub sensor: SensorId,
    /// Packet rate.
    pub sample_rate: SampleRate,
    /// A full packet (with compass) every this many packets; the compass rate
    /// `sample_rate / compass_every` must not exceed [`MAX_COMPASS_HZ`].
    pub compass_every: u8,
    /// An announce every this many data packets (0: only at boot); see
    /// [`NodeConfig::announce_phase`] for which ones.
    pub announce_every: u16,
    /// 7-bit address of the I²C-to-serial bridge on the Tier-2 link.
    pub bridge_address: u8,
    /// 7-bit address of the ADXL345 on the local bus.
    pub accel_address: u8,
    /// ADXL345 settings.
    pub accel: adxl345::Config,
    /// HMC6343 settings.
    pub compass: hmc6343::Config,
    /// Gyro settings.
    pub gyro: GyroConfig,
    /// Retry policy on the link.
    pub backoff: Backoff,
    /// HMC6343 hard-iron user calibration at boot, ms of node clock from its start to its end
    /// (module docs); 0: never. The wearer turns the board steadily twice in that time: 360°
    /// about a horizontal axis and 360° level (the datasheet's turns; sim-bus `HardIronTurns`
    /// takes 32 s, the stm32f411 board's strap gives 40 s).
    pub hard_iron_calibration_ms: u32,
}

/// The bridge's default 7-bit address on the Tier-2 link (the thesis does not give the Gumstix
/// converter's; `sim-bus` uses the same).
pub const DEFAULT_BRIDGE_ADDRESS: u8 = 0x42;

impl NodeConfig {
    /// The garment's settings for board `sensor`: 60 Hz, compass every 6th packet (10 Hz),
    /// an announce every 10 s, no hard-iron calibration.
    pub const fn garment(sensor: SensorId) -> NodeConfig {
        NodeConfig {
            sensor,
            sample_rate: SampleRate::Hz60,
            compass_every: 6,
            announce_every: 600,
            bridge_address: DEFAULT_BRIDGE_ADDRESS,
            accel_address: adxl345::ADDRESS_ALT_LOW,
            accel: adxl345::Config {
                range: adxl345::Range::G16,
                full_resolution: true,
                rate: adxl345::DataRate::Hz100,
                low_power: false,
            },
            compass: hmc6343::Config {
                rate: Some(hmc6343::OutputRate::Hz10),
            },
            gyro: GyroConfig {
                select: OutputSelect::Amplified4xWith1xFallback,
                adc_reference_mv: 3300,
            },
            backoff: Backoff {
                slot_us: 400,
                max_exponent: 4,
                max_attempts: 12,
                budget_percent: 75,
                frame_time_us: 2_500,
            },
            hard_iron_calibration_ms: 0,
        }
    }

    /// The periodic announce goes before data packet `n` when `n % announce_every` equals
    /// this (and `n > 0`; packet 0 has the boot announce). It is spread by sensor id over the
    /// interval so the garment's nine announces do not reach the bridge's FIFO in the same
    /// tick: 9 × 30 extra bytes on top of a compass tick's 9 × 23 overflow a 256-byte FIFO
    /// draining at 115 200 baud (found on the simulated garment).
    pub const fn announce_phase(&self) -> u32 {
        let every = self.announce_every as u32;
        if every == 0 {
            return 0;
        }
        (1 + self.sensor.get() as u32 * every / protocol::MAX_SENSORS as u32) % every
    }

    /// Refuse settings the node cannot keep. Every [`NodeConfig::hard_iron_calibration_ms`]
    /// is fine: the node sums its time tick by tick, past the clock's wrap.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let rate = self.sample_rate.hz();
        if self.compass_every == 0 || rate > MAX_COMPASS_HZ * self.compass_every as u16 {
            return Err(ConfigError::CompassTooFast {
                sample_rate_hz: rate,
                compass_every: self.compass_every,
            });
        }
        if self.bridge_address > 0x7F || self.accel_address > 0x7F {
            return Err(ConfigError::BadAddress);
        }
        let b = &self.backoff;
        if b.max_attempts == 0 || b.budget_percent > 100 || b.max_exponent > MAX_BACKOFF_EXPONENT {
            return Err(ConfigError::BadBackoff);
        }
        Ok(())
    }
}

/// Settings [`NodeConfig::validate`] refuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigError {
    /// The compass would be read faster than [`MAX_COMPASS_HZ`] (or `compass_every` is 0).
    CompassTooFast {
        /// The configured packet rate.
        sample_rate_hz: u16,
        /// The configured compass interval.
        compass_every: u8,
    },
    /// An I²C address does not fit 7 bits.
    BadAddress,
    /// No attempts allowed, a budget over 100 %, or a window exponent over
    /// [`MAX_BACKOFF_EXPONENT`].
    BadBackoff,
}

/// What became of one frame on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// The bridge took it after `attempts` tries.
    Sent {
        /// Writes issued, 1 without a collision.
        attempts: u8,
    },
    /// Arbitration lost until the tick's time (or the attempt limit) ran out: dropped.
    OutOfTime {
        /// Writes issued.
        attempts: u8,
    },
    /// A link error other than arbitration loss (bridge NACK, bus fault): dropped at once.
    LinkError(ErrorKind),
}

impl Delivery {
    /// The bridge took the frame.
    pub const fn sent(&self) -> bool {
        matches!(self, Delivery::Sent { .. })
    }
}

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickReport {
    /// The data packet's sequence number.
    pub seq: u8,
    /// Half or full.
    pub kind: PacketKind,
    /// Its fate on the link.
    pub delivery: Delivery,
    /// The announce sent before it this tick, if one was due.
    pub announce: Option<Delivery>,
    /// Fault bits in the packet.
    pub faults: Faults,
    /// Compass frame in the packet's header.
    pub compass_frame: CompassFrame,
    /// Saturation bits in the packet.
    pub saturation: Saturation,
    /// Time the tick took, µs (by the board's clock).
    pub busy_us: u32,
}

/// Counters since boot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeStats {
    /// Data packets built (delivered or not).
    pub data_packets: u32,
    /// Data packets the bridge took.
    pub delivered: u32,
    /// Announce packets the bridge took.
    pub announces: u32,
    /// Writes repeated after an arbitration loss.
    pub retries: u32,
    /// Frames dropped because the tick's time ran out.
    pub dropped_out_of_time: u32,
    /// Frames dropped on other link errors.
    pub dropped_link_error: u32,
    /// Times a device went from good to faulty.
    pub device_faults: u32,
    /// Successful re-initialisations of a faulty device.
    pub recoveries: u32,
    /// Compass frame changes.
    pub frame_switches: u32,
    /// Longest tick, µs.
    pub max_busy_us: u32,
}

/// xorshift32: the backoff's random source, seeded from the sensor id so the nine boards'
/// waits differ even when they collide on the same tick.
#[derive(Debug, Clone, Copy)]
struct Jitter(u32);

impl Jitter {
    fn new(sensor: SensorId) -> Jitter {
        Jitter(0x9E37_79B9 ^ (u32::from(sensor.get()) + 1).wrapping_mul(0x85EB_CA6B))
    }

    fn next(&mut self) -> u32 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        self.0 = x;
        x
    }
}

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

/// The compass frame matching a driver orientation.
pub const fn frame_of(orientation: Orientation) -> CompassFrame {
    match orientation {
        Orientation::Level => CompassFrame::Level,
        Orientation::UprightSideways => CompassFrame::UprightSideways,
        Orientation::UprightFront => CompassFrame::UprightFront,
    }
}

/// The board's |pitch| in tenths of a degree from words read in `orientation` (module docs).
pub fn board_pitch_decideg(orientation: Orientation, h: &Heading) -> i16 {
    match orientation {
        Orientation::Level => h.pitch.saturating_abs(),
        Orientation::UprightFront => {
            let rad = |deci: i16| f32::from(deci) * (core::f32::consts::PI / 1800.0);
            let s = (libm::cosf(rad(h.pitch)) * libm::cosf(rad(h.roll))).abs();
            let p = libm::asinf(s.min(1.0)) * (1800.0 / core::f32::consts::PI);
            p as i16
        }
        // Upright sideways keeps the board's x as the virtual forward axis, so its pitch word
        // is the board's pitch (the garment never selects this frame).
        Orientation::UprightSideways => h.pitch.saturating_abs(),
    }
}

/// The orientation the compass should be in after reading `h` in `current` (thesis sec.
/// 3.1.3, with the hysteresis of the module docs).
pub fn next_orientation(current: Orientation, h: &Heading) -> Orientation {
    let pitch = board_pitch_decideg(current, h);
    match current {
        Orientation::UprightFront if pitch < LEVEL_BELOW_DECIDEG => Orientation::Level,
        Orientation::UprightFront => Orientation::UprightFront,
        _ if pitch > UPRIGHT_ABOVE_DECIDEG => Orientation::UprightFront,
        other => other,
    }
}

#[cfg(test)]
mod tests;
