//! What goes over Zenoh, independent of the Zenoh crate: the key expressions a suit publishes
//! under, the envelope (Zenoh attachment) each sample carries, and the checks on the names and
//! endpoints a user gives.
//!
//! A suit named `alice` publishes each recorded topic `/x/y` on `etextile/alice/x/y`, the
//! message's JSON as the payload (the recording's own bytes and schemas), answers queries on
//! `etextile/alice/config` and holds the liveliness token `etextile/alice`.

use serde::{Deserialize, Serialize};

pub use tier2_pipeline::config::network::{check_endpoint, check_suit_name, MAX_SUIT_NAME};

/// First chunk of every key.
pub const PREFIX: &str = "etextile";

/// Key of a recorded topic (`/sensor/3/orientation`) of suit `suit`.
pub fn data_key(suit: &str, topic: &str) -> String {
    format!("{PREFIX}/{suit}/{}", topic.trim_start_matches('/'))
}

/// Key of the suit's configuration queryable.
pub fn config_key(suit: &str) -> String {
    format!("{PREFIX}/{suit}/config")
}

/// Key of the suit's liveliness token.
pub fn alive_key(suit: &str) -> String {
    format!("{PREFIX}/{suit}")
}

/// `etextile/<suit>/<rest>` → `(suit, rest)`; `None` for any other key.
pub fn split_key(key: &str) -> Option<(&str, &str)> {
    let rest = key.strip_prefix(PREFIX)?.strip_prefix('/')?;
    let (suit, topic) = rest.split_once('/')?;
    (check_suit_name(suit).is_ok() && !topic.is_empty()).then_some((suit, topic))
}

/// The Zenoh attachment of every published sample (JSON): what the payload is and when it was
/// acquired, and a per-suit sequence number so a subscriber counts what it missed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Envelope {
    /// The payload's schema (`etextile.Orientation`, `foxglove.SceneUpdate`, …).
    pub schema: String,
    /// Acquisition time of the sample, Unix ns (the recording's publish time).
    pub acquired_ns: u64,
    /// The publishing run: when it started, Unix ns (a restarted suit is a new run).
    pub run: u64,
    /// Counts every message the run offered to the network, sent or dropped.
    pub seq: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_bad_names_are_named() {
        let k = data_key("alice", "/sensor/3/orientation");
        assert_eq!(k, "etextile/alice/sensor/3/orientation");
        assert_eq!(split_key(&k), Some(("alice", "sensor/3/orientation")));
        assert_eq!(split_key("etextile/alice"), None);
        assert_eq!(split_key("other/alice/x"), None);
        assert_eq!(split_key("etextile/a*b/x"), None);
        for bad in ["", "a/b", "a*", "$x", "x y", &"n".repeat(65)] {
            let e = check_suit_name(bad).unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
        check_suit_name("suit-1.left_B").unwrap();
    }

    #[test]
    fn endpoints_are_tcp_host_port() {
        check_endpoint("tcp/127.0.0.1:7447").unwrap();
        check_endpoint("tcp/[::1]:7447").unwrap();
        for bad in [
            "udp/1.2.3.4:7447",
            "tcp/1.2.3.4",
            "tcp/:7447",
            "1.2.3.4:7447",
        ] {
            let e = check_endpoint(bad).unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
    }
}
