//! Retrying a frame that lost arbitration on the shared Tier-2 link: a randomised, growing
//! backoff inside the tick's time budget (module docs of [`super`]).

use protocol::SensorId;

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

/// xorshift32: the backoff's random source, seeded from the sensor id so the nine boards'
/// waits differ even when they collide on the same tick.
#[derive(Debug, Clone, Copy)]
pub(super) struct Jitter(u32);

impl Jitter {
    pub(super) fn new(sensor: SensorId) -> Jitter {
        Jitter(0x9E37_79B9 ^ (u32::from(sensor.get()) + 1).wrapping_mul(0x85EB_CA6B))
    }

    pub(super) fn next(&mut self) -> u32 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        self.0 = x;
        x
    }
}
