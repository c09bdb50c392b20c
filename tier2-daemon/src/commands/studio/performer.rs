//! One suit as the studio sees it: its place on the stage, what arrived, what it missed (gaps
//! in the envelope's sequence numbers), when it left and came back, and how late its samples
//! were.

use serde::Serialize;

/// Latency samples kept per suit (an hour of one suit's body frames); later ones are counted
/// only.
pub const MAX_LATENCY_SAMPLES: usize = 250_000;

/// The studio's state of one suit.
#[derive(Debug, Clone)]
pub struct Performer {
    /// Suit name.
    pub suit: String,
    /// Place on the stage (0, 1, …, in order of first arrival; kept when it comes back).
    pub slot: usize,
    /// The run (its start, Unix ns) and sequence number of the last message.
    last: Option<(u64, u64)>,
    messages: u64,
    bytes: u64,
    missed: u64,
    restarts: u64,
    joins: u64,
    leaves: u64,
    configs: u64,
    /// Zenoh timestamp (the suit's clock at the put) → arrival (the studio's clock), µs.
    network_us: Vec<f64>,
    /// Acquisition → the suit's put (its Zenoh timestamp), both on the suit's clock, µs.
    suit_us: Vec<f64>,
    /// Sequence numbers of the first message seen of each run: missed before the link was up.
    missed_at_start: u64,
}

/// What the studio says about one suit at the end.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PerformerSummary {
    /// Suit name.
    pub suit: String,
    /// Place on the stage.
    pub slot: usize,
    /// Messages recorded.
    pub messages: u64,
    /// Payload bytes recorded.
    pub bytes: u64,
    /// Messages the suit offered that never arrived (sequence gaps; includes the suit's own
    /// queue drops).
    pub missed: u64,
    /// Times the suit started again (its sequence went back to the start).
    pub restarts: u64,
    /// Liveliness: appearances and disappearances seen.
    pub joins: u64,
    /// See `joins`.
    pub leaves: u64,
    /// Configuration answers received.
    pub configs: u64,
    /// Suit's put → studio's arrival, median and 99th percentile, µs (same clock on one
    /// machine; across machines this includes the clocks' offset).
    pub network_p50_us: Option<f64>,
    /// See `network_p50_us`.
    pub network_p99_us: Option<f64>,
    /// Acquisition → the suit's put, median and 99th percentile, µs: the suit's pipeline,
    /// recording and publish queue (one clock).
    pub suit_p50_us: Option<f64>,
    /// See `suit_p50_us`.
    pub suit_p99_us: Option<f64>,
    /// Of `missed`, those before the first message of a run arrived (the link coming up).
    pub missed_at_start: u64,
}

impl Performer {
    /// A suit first seen now, at `slot`.
    pub fn new(suit: &str, slot: usize) -> Performer {
        Performer {
            suit: suit.to_string(),
            slot,
            last: None,
            messages: 0,
            bytes: 0,
            missed: 0,
            restarts: 0,
            joins: 0,
            leaves: 0,
            configs: 0,
            network_us: Vec::new(),
            suit_us: Vec::new(),
            missed_at_start: 0,
        }
    }

    /// One message of run `run` with sequence number `seq`, `bytes` long; latencies in µs
    /// when the sample had a Zenoh timestamp: (suit's put → arrival, acquisition → put).
    pub fn arrived(&mut self, run: u64, seq: u64, bytes: usize, latency: Option<(f64, f64)>) {
        match self.last {
            Some((r, last)) if r == run => self.missed += seq.saturating_sub(last + 1),
            Some(_) => {
                // A new process: it numbers from 0 again.
                self.restarts += 1;
                self.missed += seq;
                self.missed_at_start += seq;
                tracing::info!(suit = %self.suit, "suit started again");
            }
            None => {
                self.missed += seq;
                self.missed_at_start += seq;
            }
        }
        self.last = Some((run, seq));
        self.messages += 1;
        self.bytes += bytes as u64;
        if let Some((network, suit)) = latency {
            if self.network_us.len() < MAX_LATENCY_SAMPLES {
                self.network_us.push(network);
                self.suit_us.push(suit);
            }
        }
    }

    /// Liveliness: the suit appeared (`true`) or went away.
    pub fn alive(&mut self, present: bool) {
        if present {
            self.joins += 1;
        } else {
            self.leaves += 1;
        }
    }

    /// Its configuration arrived.
    pub fn configured(&mut self) {
        self.configs += 1;
    }

    /// The summary.
    pub fn summary(&self) -> PerformerSummary {
        let (n50, n99) = percentiles(&self.network_us);
        let (s50, s99) = percentiles(&self.suit_us);
        PerformerSummary {
            suit: self.suit.clone(),
            slot: self.slot,
            messages: self.messages,
            bytes: self.bytes,
            missed: self.missed,
            restarts: self.restarts,
            joins: self.joins,
            leaves: self.leaves,
            configs: self.configs,
            network_p50_us: n50,
            network_p99_us: n99,
            suit_p50_us: s50,
            suit_p99_us: s99,
            missed_at_start: self.missed_at_start,
        }
    }
}

/// Median and 99th percentile (nearest rank), `None` when empty.
pub fn percentiles(values: &[f64]) -> (Option<f64>, Option<f64>) {
    if values.is_empty() {
        return (None, None);
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (Some(at(0.5)), Some(at(0.99)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_and_restarts_are_counted() {
        let mut p = Performer::new("a", 0);
        for seq in [0, 1, 2, 5, 6] {
            p.arrived(7, seq, 10, Some((1.0, 2.0)));
        }
        // Started again; its first 3 messages never came.
        for seq in [3, 4] {
            p.arrived(8, seq, 10, None);
        }
        let s = p.summary();
        assert_eq!(
            (s.messages, s.missed, s.restarts, s.bytes),
            (7, 2 + 3, 1, 70)
        );
        assert_eq!(s.network_p50_us, Some(1.0));
        assert_eq!(percentiles(&[3.0, 1.0, 2.0]), (Some(2.0), Some(3.0)));
    }
}
