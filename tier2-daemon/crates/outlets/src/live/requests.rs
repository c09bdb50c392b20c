//! What a live client may ask, and the answers: `subscribe` and `unsubscribe` change its
//! subscriptions; anything the server does not offer, or a request that names an unknown
//! channel, a subscription id already in use or one it never made, is answered with a `status`
//! message of level error (foxglove.websocket.v1: `{"op":"status","level":2,"message":…}`),
//! and the rest of the request still applies.
//!
//! Pure functions of the text and the current state, so the fuzz target and the tests drive
//! them without a socket; the work per request is bounded (at most
//! [`MAX_SUBSCRIPTIONS`] subscriptions, each id looked up once), so no request can hold the
//! publishing path up.

use std::collections::{BTreeMap, BTreeSet};

use serde::Deserialize;

/// Status level `error` of the protocol.
pub const STATUS_ERROR: u8 = 2;
/// Most subscriptions one client may hold (the recording has a few dozen channels).
pub const MAX_SUBSCRIPTIONS: usize = 1024;
/// Most status messages sent for one request; the rest are summed up in one more.
pub const MAX_STATUS_PER_REQUEST: usize = 8;

/// A client's subscriptions: subscription id → channel id, one channel per id.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Subscriptions {
    by_id: BTreeMap<u32, u32>,
}

impl Subscriptions {
    /// Channel id → the subscription ids on it (what publishing needs).
    pub fn by_channel(&self) -> BTreeMap<u32, Vec<u32>> {
        let mut out: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (&sub, &channel) in &self.by_id {
            out.entry(channel).or_default().push(sub);
        }
        out
    }

    /// How many it holds.
    pub fn len(&self) -> usize {
        self.by_id.len()
    }

    /// True when it holds none.
    pub fn is_empty(&self) -> bool {
        self.by_id.is_empty()
    }
}

#[derive(Deserialize)]
struct Op<'a> {
    #[serde(borrow)]
    op: Option<std::borrow::Cow<'a, str>>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct Subscribe {
    subscriptions: Vec<SubscribeItem>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct SubscribeItem {
    id: u32,
    channel_id: u32,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct Unsubscribe {
    subscription_ids: Vec<u32>,
}

/// The outcome of one request.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Outcome {
    /// True when the subscriptions changed.
    pub changed: bool,
    /// Status messages to send (JSON text).
    pub status: Vec<String>,
}

fn status(message: &str) -> String {
    serde_json::json!({"op": "status", "level": STATUS_ERROR, "message": message}).to_string()
}

/// Apply the text request `text` to `subs`, given the channels advertised.
pub fn handle(text: &str, subs: &mut Subscriptions, channels: &BTreeSet<u32>) -> Outcome {
    let mut errors = Vec::new();
    let mut changed = false;
    match serde_json::from_str::<Op>(text) {
        Err(e) => errors.push(format!("request is not a JSON object with an \"op\": {e}")),
        Ok(Op { op: None }) => errors.push("request has no \"op\"".to_string()),
        Ok(Op { op: Some(op) }) => match op.as_ref() {
            "subscribe" => match serde_json::from_str::<Subscribe>(text) {
                Err(e) => errors.push(format!("bad subscribe request: {e}")),
                Ok(req) => {
                    for s in req.subscriptions {
                        if subs.by_id.contains_key(&s.id) {
                            errors.push(format!(
                                "subscription id {} is already in use; subscription to channel {} ignored",
                                s.id, s.channel_id
                            ));
                        } else if !channels.contains(&s.channel_id) {
                            errors.push(format!(
                                "channel {} is not advertised; subscription {} ignored",
                                s.channel_id, s.id
                            ));
                        } else if subs.by_id.len() >= MAX_SUBSCRIPTIONS {
                            errors.push(format!(
                                "at most {MAX_SUBSCRIPTIONS} subscriptions per client; \
                                 subscription {} ignored",
                                s.id
                            ));
                        } else {
                            subs.by_id.insert(s.id, s.channel_id);
                            changed = true;
                        }
                    }
                }
            },
            "unsubscribe" => match serde_json::from_str::<Unsubscribe>(text) {
                Err(e) => errors.push(format!("bad unsubscribe request: {e}")),
                Ok(req) => {
                    for id in req.subscription_ids {
                        if subs.by_id.remove(&id).is_some() {
                            changed = true;
                        } else {
                            errors.push(format!("no subscription with id {id} to unsubscribe"));
                        }
                    }
                }
            },
            "advertise" | "unadvertise" | "clientMessageData" => errors.push(format!(
                "{op}: this server does not accept client publishing (capability clientPublish \
                 not offered)"
            )),
            other => errors.push(format!(
                "operation {other:?} is not supported by this server"
            )),
        },
    }
    let mut status_out: Vec<String> = errors
        .iter()
        .take(MAX_STATUS_PER_REQUEST)
        .map(|m| status(m))
        .collect();
    if errors.len() > MAX_STATUS_PER_REQUEST {
        status_out.push(status(&format!(
            "and {} more errors in the same request",
            errors.len() - MAX_STATUS_PER_REQUEST
        )));
    }
    Outcome {
        changed,
        status: status_out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channels() -> BTreeSet<u32> {
        [1, 2, 3].into_iter().collect()
    }

    fn level(s: &str) -> u64 {
        serde_json::from_str::<serde_json::Value>(s).unwrap()["level"]
            .as_u64()
            .unwrap()
    }

    #[test]
    fn subscribe_and_unsubscribe_apply_and_report_nothing() {
        let mut subs = Subscriptions::default();
        let o = handle(
            r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":1}]}"#,
            &mut subs,
            &channels(),
        );
        assert!(o.changed && o.status.is_empty());
        assert_eq!(subs.by_channel()[&1], vec![7, 8]);
        let o = handle(
            r#"{"op":"unsubscribe","subscriptionIds":[7]}"#,
            &mut subs,
            &channels(),
        );
        assert!(o.changed && o.status.is_empty());
        assert_eq!(subs.len(), 1);
    }

    #[test]
    fn a_reused_id_keeps_one_channel_and_answers_with_an_error() {
        let mut subs = Subscriptions::default();
        let _ = handle(
            r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]}"#,
            &mut subs,
            &channels(),
        );
        let o = handle(
            r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":2}]}"#,
            &mut subs,
            &channels(),
        );
        assert!(!o.changed);
        assert_eq!(o.status.len(), 1);
        assert_eq!(level(&o.status[0]), u64::from(STATUS_ERROR));
        assert!(o.status[0].contains("already in use"));
        assert_eq!(subs.by_channel().len(), 1, "id 1 carries only channel 1");
    }

    #[test]
    fn unknown_channels_ids_and_operations_are_errors() {
        let mut subs = Subscriptions::default();
        for (text, needle) in [
            (
                r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]}"#,
                "not advertised",
            ),
            (
                r#"{"op":"unsubscribe","subscriptionIds":[5]}"#,
                "no subscription",
            ),
            (r#"{"op":"advertise","channels":[]}"#, "client publishing"),
            (
                r#"{"op":"getParameters","parameterNames":[]}"#,
                "not supported",
            ),
            (r#"{"op":"subscribe","subscriptions":7}"#, "bad subscribe"),
            (r#"[1,2]"#, "not a JSON object"),
            (r#"{"x":1}"#, "has no"),
        ] {
            let o = handle(text, &mut subs, &channels());
            assert_eq!(o.status.len(), 1, "{text}");
            assert!(o.status[0].contains(needle), "{text}: {}", o.status[0]);
            assert_eq!(level(&o.status[0]), 2);
        }
        assert!(subs.is_empty());
    }

    #[test]
    fn a_huge_request_is_bounded_work_and_few_replies() {
        let mut subs = Subscriptions::default();
        let ids: Vec<String> = (0..150_000).map(|i| i.to_string()).collect();
        let text = format!(
            r#"{{"op":"unsubscribe","subscriptionIds":[{}]}}"#,
            ids.join(",")
        );
        let start = std::time::Instant::now();
        let o = handle(&text, &mut subs, &channels());
        assert_eq!(o.status.len(), MAX_STATUS_PER_REQUEST + 1);
        // 150,000 look-ups in a map of none: milliseconds (the old code took 28 s holding
        // the publishing lock); generous for a loaded debug build.
        assert!(start.elapsed() < std::time::Duration::from_secs(2));
        let many: Vec<String> = (0..2000)
            .map(|i| format!(r#"{{"id":{i},"channelId":1}}"#))
            .collect();
        let text = format!(
            r#"{{"op":"subscribe","subscriptions":[{}]}}"#,
            many.join(",")
        );
        let _ = handle(&text, &mut subs, &channels());
        assert_eq!(subs.len(), MAX_SUBSCRIPTIONS);
    }
}
