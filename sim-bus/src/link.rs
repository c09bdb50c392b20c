//! The Tier-2 link (thesis sec. 3.2, 4.2): one shared multi-master I²C bus on which every Tier-1
//! board writes its frames to the I²C-to-serial bridge, and the bridge's FIFO drained by a UART.
//!
//! ## Bus
//! Each master's transaction wants the bus from its board clock's current time for
//! [`crate::i2c::transaction_bits`] bit times at [`LinkConfig::bitrate_hz`]. The bus keeps the
//! intervals it has granted. A new transaction that would overlap a granted one:
//! - **started within [`LinkConfig::arbitration_window_ns`] of it** (both masters saw an idle
//!   bus and issued START together): it loses arbitration — `ErrorKind::ArbitrationLoss`. On
//!   the wire the loss happens at the first data bit where the two frames differ, so the
//!   loser's clock advances to that bit, and it must retry. Which master loses is a
//!   simplification: ticks run to completion, so a transaction already granted cannot be
//!   revoked, and the master simulated later always loses (real wired-AND arbitration picks the
//!   one sending 0 against a 1); the choice is still deterministic;
//! - **otherwise** the master waits, as a real one does for a busy bus, until the granted
//!   transaction's STOP plus the bus-free time t_BUF (4.7 µs at 100 kHz, 1.3 µs at 400 kHz),
//!   and tries again. Waiting is not an error; it shows in [`LinkStats::waits`]. (A
//!   transaction that would start *before* a granted one but run into it waits too — the other
//!   order in simulation; the causality flip only reorders frames, never overlaps them.)
//!
//! So the bus is never double-booked and its busy time is exactly the sum of granted
//! transactions' durations.
//!
//! ## Bridge and UART
//! The bridge acknowledges writes to [`LinkConfig::bridge_address`] (other addresses, and reads,
//! are not acknowledged) and receives each data byte at the end of its ACK bit. Bytes go into a
//! FIFO of [`LinkConfig::fifo_capacity`]; a byte arriving at a full FIFO is dropped and counted
//! ([`LinkStats::fifo_overflow_bytes`]). The UART takes the FIFO's head whenever its shift
//! register is free and sends it in `uart_bits_per_byte / baud` seconds (8N1: 10 bits); each byte
//! is delivered to the caller's [`UartSink`] timestamped with the end of its stop bit.
//!
//! Because ticks of different boards run one after another, byte arrivals are staged and only
//! committed to the FIFO up to a *settle horizon* no future transaction can precede — the
//! scheduler passes the earliest next tick time ([`Tier2Link::settle`]).

use crate::clock::SimClock;
use crate::i2c::{bits_ns, transaction_bits, SimI2cError, NACK_BITS};
use core::cell::RefCell;
use embedded_hal::i2c::{ErrorType, Operation};

/// Largest FIFO the no_std bridge can be configured with, bytes.
pub const FIFO_MAX: usize = 4096;
/// Bytes that can be staged between settles (all boards' writes in one scheduler step).
pub const PENDING_MAX: usize = 2048;
/// Granted transactions remembered for conflict checks.
pub const LOG_MAX: usize = 64;

/// Default bridge address (7-bit). The thesis does not give the Gumstix converter's address;
/// any free address works, this one is documented for the firmware.
pub const DEFAULT_BRIDGE_ADDRESS: u8 = 0x42;

/// Link configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkConfig {
    /// Bus clock, Hz: 400 000 (fast mode). Standard mode (100 kHz) cannot carry nine boards at
    /// 60 Hz: a 21-byte frame takes 2 ms at 100 kHz, so 540 frames/s would need 108 % of the bus.
    pub bitrate_hz: u32,
    /// Two STARTs closer than this collide, ns. Default: one bit time (a master that sees
    /// another's START more than a bit earlier defers to it).
    pub arbitration_window_ns: u64,
    /// Bridge's 7-bit address.
    pub bridge_address: u8,
    /// FIFO size, bytes (clamped to [`FIFO_MAX`]); default 512 (the thesis does not give the
    /// converter's; 512 rides out the bursts of nine boards' compass ticks at 115 200 baud).
    pub fifo_capacity: usize,
    /// UART baud rate: 115 200 (SENSORS.md).
    pub baud: u32,
    /// Bits per UART byte: 10 (8N1).
    pub uart_bits_per_byte: u32,
    /// Fault knob: probability (0..=1) that a UART byte arrives with one bit flipped (line
    /// noise on the serial cable), drawn from the garment's seed. Default 0.
    pub uart_corrupt_byte_rate: f64,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig::at_bitrate(400_000)
    }
}

impl LinkConfig {
    /// Defaults with the bus at `hz` (the window is one bit time).
    pub fn at_bitrate(hz: u32) -> LinkConfig {
        LinkConfig {
            bitrate_hz: hz,
            arbitration_window_ns: 1_000_000_000 / hz.max(1) as u64,
            bridge_address: DEFAULT_BRIDGE_ADDRESS,
            fifo_capacity: 512,
            baud: 115_200,
            uart_bits_per_byte: 10,
            uart_corrupt_byte_rate: 0.0,
        }
    }
    /// Bus-free time between STOP and the next START (I²C spec t_BUF), ns.
    pub fn bus_free_ns(&self) -> u64 {
        if self.bitrate_hz > 100_000 {
            1_300
        } else {
            4_700
        }
    }
    /// One UART byte's time, ns.
    pub fn uart_byte_ns(&self) -> u64 {
        self.uart_bits_per_byte as u64 * 1_000_000_000 / self.baud.max(1) as u64
    }
}

/// Counters, all since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// Transactions granted the bus (acknowledged or not).
    pub transactions: u64,
    /// Transactions the bridge acknowledged (frames).
    pub frames: u64,
    /// Data bytes the bridge received.
    pub bytes_received: u64,
    /// Nanoseconds the bus was busy (Σ granted transaction durations).
    pub busy_ns: u64,
    /// Arbitration losses reported to masters.
    pub arbitration_losses: u64,
    /// Times a master had to wait for a busy bus.
    pub waits: u64,
    /// Transactions not acknowledged (wrong address, reads).
    pub nacks: u64,
    /// Bytes dropped at a full FIFO.
    pub fifo_overflow_bytes: u64,
    /// Bytes dropped because the staging area was full (never expected; see [`PENDING_MAX`]).
    pub staging_overflow_bytes: u64,
    /// Bytes the UART has sent.
    pub uart_bytes: u64,
    /// UART bytes corrupted by [`LinkConfig::uart_corrupt_byte_rate`].
    pub uart_corrupted_bytes: u64,
    /// Largest FIFO fill seen, bytes.
    pub fifo_high_water: u64,
}

/// Receives the bridge's UART output.
pub trait UartSink {
    /// One byte, fully received at `t_ns`.
    fn byte(&mut self, t_ns: u64, byte: u8);
}

impl<F: FnMut(u64, u8)> UartSink for F {
    fn byte(&mut self, t_ns: u64, byte: u8) {
        self(t_ns, byte)
    }
}

/// A sink that only counts (for benchmarks and no_std callers that do not keep the stream).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CountingSink {
    /// Bytes seen.
    pub bytes: u64,
    /// A running FNV-1a hash of (time, byte) pairs: equal streams give equal hashes.
    pub hash: u64,
}

impl UartSink for CountingSink {
    fn byte(&mut self, t_ns: u64, byte: u8) {
        if self.bytes == 0 {
            self.hash = 0xCBF2_9CE4_8422_2325;
        }
        self.bytes += 1;
        for b in t_ns.to_le_bytes().iter().chain(core::iter::once(&byte)) {
            self.hash ^= *b as u64;
            self.hash = self.hash.wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Grant {
    start: u64,
    end: u64,
    head: [u8; 8],
    head_len: u8,
}

struct LinkState {
    log: [Grant; LOG_MAX],
    log_len: usize,
    pending: [(u64, u8); PENDING_MAX],
    pending_len: usize,
    fifo: [(u64, u8); FIFO_MAX],
    fifo_head: usize,
    fifo_len: usize,
    tx_free_at: u64,
    stats: LinkStats,
    noise_key: u64,
}

/// The shared bus, the bridge and its UART.
pub struct Tier2Link {
    config: LinkConfig,
    state: RefCell<LinkState>,
}

impl core::fmt::Debug for Tier2Link {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Tier2Link")
            .field("config", &self.config)
            .field("stats", &self.stats())
            .finish()
    }
}

impl Tier2Link {
    /// An idle link (line-noise stream seeded with 0; see [`Tier2Link::with_seed`]).
    pub fn new(config: LinkConfig) -> Tier2Link {
        Tier2Link::with_seed(config, 0)
    }

    /// An idle link whose fault draws come from `seed`.
    pub fn with_seed(mut config: LinkConfig, seed: u64) -> Tier2Link {
        config.fifo_capacity = config.fifo_capacity.clamp(1, FIFO_MAX);
        Tier2Link {
            config,
            state: RefCell::new(LinkState {
                log: [Grant::default(); LOG_MAX],
                log_len: 0,
                pending: [(0, 0); PENDING_MAX],
                pending_len: 0,
                fifo: [(0, 0); FIFO_MAX],
                fifo_head: 0,
                fifo_len: 0,
                tx_free_at: 0,
                stats: LinkStats::default(),
                noise_key: crate::rng::derive(seed, 0x11AE),
            }),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &LinkConfig {
        &self.config
    }

    /// Counters so far.
    pub fn stats(&self) -> LinkStats {
        self.state.borrow().stats
    }

    /// Bytes waiting in the FIFO now (after the last settle).
    pub fn fifo_len(&self) -> usize {
        self.state.borrow().fifo_len
    }

    /// Bytes received but not yet settled into the FIFO.
    pub fn staged_len(&self) -> usize {
        self.state.borrow().pending_len
    }

    /// A master's handle on the bus; `clock` is that board's clock.
    pub fn master<'a>(&'a self, clock: &'a SimClock) -> LinkBus<'a> {
        LinkBus { link: self, clock }
    }

    /// One master's write of `ops` at its clock's time (see the module docs for the rules).
    fn master_transaction(
        &self,
        clock: &SimClock,
        address: u8,
        ops: &mut [Operation<'_>],
    ) -> Result<(), SimI2cError> {
        let cfg = self.config;
        let hz = cfg.bitrate_hz;
        let to_bridge =
            address == cfg.bridge_address && ops.iter().all(|o| matches!(o, Operation::Write(_)));
        let lengths = ops.iter().map(|op| match op {
            Operation::Read(b) => b.len(),
            Operation::Write(b) => b.len(),
        });
        let bits = if to_bridge {
            transaction_bits(lengths)
        } else {
            NACK_BITS
        };
        let dur = bits_ns(bits, hz);
        // The first data bytes decide arbitration against a simultaneous starter.
        let mut head = [0u8; 8];
        let mut head_len = 0usize;
        for op in ops.iter() {
            if let Operation::Write(b) = op {
                for &x in b.iter() {
                    if head_len < 8 {
                        head[head_len] = x;
                        head_len += 1;
                    }
                }
            }
        }
        let mut st = self.state.borrow_mut();
        let mut t = clock.now_ns();
        loop {
            let conflict = st.log[..st.log_len]
                .iter()
                .filter(|g| g.start < t + dur && g.end > t)
                .min_by_key(|g| g.start)
                .copied();
            let Some(g) = conflict else { break };
            if g.start.abs_diff(t) < cfg.arbitration_window_ns && address == cfg.bridge_address {
                // Same address: the loss happens in the data, at the first differing bit.
                let n = (g.head_len as usize).min(head_len);
                let mut lost_bit = 9 + 9 * n as u64; // identical heads: assume lost after them
                for (i, (a, b)) in g.head[..n].iter().zip(&head[..n]).enumerate() {
                    let diff = a ^ b;
                    if diff != 0 {
                        lost_bit = 1 + 9 + 9 * i as u64 + diff.leading_zeros() as u64 + 1;
                        break;
                    }
                }
                st.stats.arbitration_losses += 1;
                clock.set_ns(t.max(g.start) + bits_ns(lost_bit, hz));
                return Err(SimI2cError::ARBITRATION_LOSS);
            } else if g.start.abs_diff(t) < cfg.arbitration_window_ns {
                // Different addresses: the loss happens within the address byte.
                st.stats.arbitration_losses += 1;
                clock.set_ns(t.max(g.start) + bits_ns(9, hz));
                return Err(SimI2cError::ARBITRATION_LOSS);
            }
            st.stats.waits += 1;
            t = g.end + cfg.bus_free_ns();
        }
        // Grant [t, t + dur).
        if st.log_len == LOG_MAX {
            st.log.copy_within(1.., 0);
            st.log_len -= 1;
        }
        let n = st.log_len;
        st.log[n] = Grant {
            start: t,
            end: t + dur,
            head,
            head_len: head_len as u8,
        };
        st.log_len += 1;
        st.stats.transactions += 1;
        st.stats.busy_ns += dur;
        clock.set_ns(t + dur);
        if !to_bridge {
            st.stats.nacks += 1;
            return Err(SimI2cError::ADDRESS_NACK);
        }
        st.stats.frames += 1;
        // Byte i of the frame is complete after START, address, i+1 data bytes (9 bits each),
        // plus one repeated START per earlier operation.
        let mut bit = 1 + 9u64;
        let mut first_op = true;
        for op in ops.iter() {
            let Operation::Write(b) = op else { continue };
            if !first_op {
                bit += 1 + 9;
            }
            first_op = false;
            for &x in b.iter() {
                bit += 9;
                st.stats.bytes_received += 1;
                st.stage(t + bits_ns(bit, hz), x);
            }
        }
        Ok(())
    }

    /// Commit every staged byte received at or before `horizon_ns` into the FIFO, run the UART up
    /// to `horizon_ns`, and hand its output to `sink`. Callers must guarantee no transaction
    /// will start before `horizon_ns` (the scheduler uses the earliest next tick).
    pub fn settle(&self, horizon_ns: u64, sink: &mut dyn UartSink) {
        let cfg = self.config;
        let mut st = self.state.borrow_mut();
        let mut used = 0;
        while used < st.pending_len && st.pending[used].0 <= horizon_ns {
            let (t, b) = st.pending[used];
            st.uart_until(t, &cfg, sink);
            if st.fifo_len >= cfg.fifo_capacity {
                st.stats.fifo_overflow_bytes += 1;
            } else {
                let i = (st.fifo_head + st.fifo_len) % FIFO_MAX;
                st.fifo[i] = (t, b);
                st.fifo_len += 1;
                st.stats.fifo_high_water = st.stats.fifo_high_water.max(st.fifo_len as u64);
            }
            used += 1;
        }
        let len = st.pending_len;
        st.pending.copy_within(used..len, 0);
        st.pending_len -= used;
        st.uart_until(horizon_ns, &cfg, sink);
        // Grants that ended before the horizon can no longer conflict with anything.
        let mut keep = 0;
        for i in 0..st.log_len {
            if st.log[i].end + cfg.bus_free_ns() > horizon_ns {
                st.log[keep] = st.log[i];
                keep += 1;
            }
        }
        st.log_len = keep;
    }
}

impl LinkState {
    /// Insert a received byte, keeping the staging area sorted by time.
    fn stage(&mut self, t: u64, b: u8) {
        if self.pending_len == PENDING_MAX {
            self.stats.staging_overflow_bytes += 1;
            return;
        }
        let mut i = self.pending_len;
        while i > 0 && self.pending[i - 1].0 > t {
            i -= 1;
        }
        let len = self.pending_len;
        self.pending.copy_within(i..len, i + 1);
        self.pending[i] = (t, b);
        self.pending_len += 1;
    }

    /// Send every FIFO byte whose transmission starts at or before `until`.
    fn uart_until(&mut self, until: u64, cfg: &LinkConfig, sink: &mut dyn UartSink) {
        let byte_ns = cfg.uart_byte_ns();
        while self.fifo_len > 0 {
            let (arrival, b) = self.fifo[self.fifo_head];
            let start = arrival.max(self.tx_free_at);
            if start > until {
                break;
            }
            self.fifo_head = (self.fifo_head + 1) % FIFO_MAX;
            self.fifo_len -= 1;
            self.tx_free_at = start + byte_ns;
            let index = self.stats.uart_bytes;
            self.stats.uart_bytes += 1;
            let mut b = b;
            if cfg.uart_corrupt_byte_rate > 0.0
                && crate::rng::uniform_at(self.noise_key, index) < cfg.uart_corrupt_byte_rate
            {
                b ^= 1 << (crate::rng::mix64(self.noise_key ^ index) % 8);
                self.stats.uart_corrupted_bytes += 1;
            }
            sink.byte(self.tx_free_at, b);
        }
    }
}

/// One master's handle on the Tier-2 bus: an [`embedded_hal::i2c::I2c`] whose transactions take
/// bus time on that board's clock.
#[derive(Clone, Copy)]
pub struct LinkBus<'a> {
    link: &'a Tier2Link,
    clock: &'a SimClock,
}

impl core::fmt::Debug for LinkBus<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LinkBus")
            .field("now_ns", &self.clock.now_ns())
            .finish()
    }
}

impl ErrorType for LinkBus<'_> {
    type Error = SimI2cError;
}

impl embedded_hal::i2c::I2c for LinkBus<'_> {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), Self::Error> {
        self.link
            .master_transaction(self.clock, address, operations)
    }
}

/// The bridge's output kept in memory: bytes and their arrival times (std only).
#[cfg(feature = "std")]
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TimedBytes {
    /// The bytes, in order.
    pub bytes: std::vec::Vec<u8>,
    /// When each was fully received, ns.
    pub times_ns: std::vec::Vec<u64>,
}

#[cfg(feature = "std")]
impl UartSink for TimedBytes {
    fn byte(&mut self, t_ns: u64, byte: u8) {
        self.bytes.push(byte);
        self.times_ns.push(t_ns);
    }
}
