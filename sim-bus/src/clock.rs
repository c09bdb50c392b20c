//! Simulated time. One [`SimClock`] per Tier-1 board, in **nanoseconds** since the start of the
//! simulation (u64: 584 years of range). Every device model on the board reads it; bus
//! transactions, ADC conversions and [`SimDelay`] advance it. All boards share one timebase
//! (the scheduler starts each tick at the board's own tick time), so a clock value means the same
//! instant on every board.

use core::cell::Cell;

/// Nanoseconds per second.
pub const NS_PER_S: u64 = 1_000_000_000;

/// A board's clock: interior-mutable so that every handle of the board can share `&SimClock`.
#[derive(Debug, Default)]
pub struct SimClock {
    now_ns: Cell<u64>,
}

impl SimClock {
    /// A clock at t = 0.
    pub const fn new() -> SimClock {
        SimClock {
            now_ns: Cell::new(0),
        }
    }
    /// Now, in ns.
    pub fn now_ns(&self) -> u64 {
        self.now_ns.get()
    }
    /// Now, in seconds.
    pub fn now_s(&self) -> f64 {
        self.now_ns.get() as f64 * 1e-9
    }
    /// Set the time (the scheduler does this at each tick; tests may too).
    pub fn set_ns(&self, t: u64) {
        self.now_ns.set(t);
    }
    /// Let `dt` ns pass.
    pub fn advance_ns(&self, dt: u64) {
        self.now_ns.set(self.now_ns.get().saturating_add(dt));
    }
    /// Move forward to `t` if the clock is behind it; never moves backwards.
    pub fn advance_to(&self, t: u64) {
        if t > self.now_ns.get() {
            self.now_ns.set(t);
        }
    }
}

/// An [`embedded_hal::delay::DelayNs`] that lets simulated time pass on one board's clock.
#[derive(Debug, Clone, Copy)]
pub struct SimDelay<'a> {
    clock: &'a SimClock,
}

impl<'a> SimDelay<'a> {
    /// A delay on `clock`.
    pub fn new(clock: &'a SimClock) -> SimDelay<'a> {
        SimDelay { clock }
    }
    /// The clock it advances.
    pub fn clock(&self) -> &'a SimClock {
        self.clock
    }
}

impl embedded_hal::delay::DelayNs for SimDelay<'_> {
    fn delay_ns(&mut self, ns: u32) {
        self.clock.advance_ns(ns as u64);
    }
    fn delay_us(&mut self, us: u32) {
        self.clock.advance_ns(us as u64 * 1_000);
    }
    fn delay_ms(&mut self, ms: u32) {
        self.clock.advance_ns(ms as u64 * 1_000_000);
    }
}
