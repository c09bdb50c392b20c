//! Fault injection: one [`FaultKnobs`] on every device model, reused by tests and fuzzers
//! (STYLE.md, "Simulated hardware").

use crate::rng;

/// What can go wrong with a device. All knobs off by default.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultKnobs {
    /// The part is not fitted (or its supply is open): its address is never acknowledged, the
    /// ADC sees the pin floating low and the converter reports an error.
    pub absent: bool,
    /// After this many successful transactions (I²C) or conversions (ADC) the part stops
    /// answering for good, as a part with a cracked joint does: NACK / ADC error from then on.
    pub nack_after: Option<u32>,
    /// The output freezes: data registers (or ADC voltages) keep the value they had when the
    /// knob was switched on, though the part still answers.
    pub stuck_output: bool,
    /// Probability (0..=1) that each byte read from the part (or each ADC count) has one random
    /// bit flipped, as a marginal bus would.
    pub corrupt_byte_rate: f64,
}

/// The running state behind [`FaultKnobs`] (counters and the corruption stream).
#[derive(Debug, Clone)]
pub struct FaultState {
    /// The knobs; change them at any time.
    pub knobs: FaultKnobs,
    transactions: u32,
    corrupt_key: u64,
    corrupt_index: u64,
    /// Bytes (or counts) corrupted so far.
    pub corrupted: u64,
}

impl FaultState {
    /// Knobs with the corruption stream seeded by `seed`.
    pub fn new(knobs: FaultKnobs, seed: u64) -> FaultState {
        FaultState {
            knobs,
            transactions: 0,
            corrupt_key: rng::derive(seed, 0xFA17),
            corrupt_index: 0,
            corrupted: 0,
        }
    }

    /// Called at the start of every transaction: false when the part must not answer.
    pub fn admit(&mut self) -> bool {
        if self.knobs.absent {
            return false;
        }
        if let Some(n) = self.knobs.nack_after {
            if self.transactions >= n {
                return false;
            }
        }
        self.transactions = self.transactions.saturating_add(1);
        true
    }

    /// Transactions answered so far.
    pub fn transactions(&self) -> u32 {
        self.transactions
    }

    /// Flip random bits in `bytes` at the configured rate.
    pub fn corrupt(&mut self, bytes: &mut [u8]) {
        if self.knobs.corrupt_byte_rate <= 0.0 {
            return;
        }
        for b in bytes {
            let i = self.corrupt_index;
            self.corrupt_index += 1;
            if rng::uniform_at(self.corrupt_key, i) < self.knobs.corrupt_byte_rate {
                let bit = (rng::mix64(self.corrupt_key ^ i) % 8) as u8;
                *b ^= 1 << bit;
                self.corrupted += 1;
            }
        }
    }

    /// Flip one random bit of a 10-bit ADC count at the configured rate.
    pub fn corrupt_count(&mut self, count: u16) -> u16 {
        if self.knobs.corrupt_byte_rate <= 0.0 {
            return count;
        }
        let i = self.corrupt_index;
        self.corrupt_index += 1;
        if rng::uniform_at(self.corrupt_key, i) < self.knobs.corrupt_byte_rate {
            self.corrupted += 1;
            count ^ (1 << (rng::mix64(self.corrupt_key ^ i) % 10) as u16)
        } else {
            count
        }
    }
}
