//! The checks on what `[network]` and the command line name: a Zenoh suit name (a key chunk
//! and a topic prefix) and an endpoint (the one link the build carries).

/// The longest suit name (it is a topic prefix in every studio recording).
pub const MAX_SUIT_NAME: usize = 64;

/// A suit name is one key chunk and one topic prefix: 1 to 64 of `A–Z a–z 0–9 - _ .`
/// (no `/`, and none of Zenoh's wildcards `*`, `$`, `?`, `#`).
pub fn check_suit_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name.len() > MAX_SUIT_NAME {
        return Err(format!(
            "suit name `{name}` must be 1 to {MAX_SUIT_NAME} characters"
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')))
    {
        return Err(format!(
            "suit name `{name}` holds `{c}`: use letters, digits, `-`, `_` and `.`"
        ));
    }
    Ok(())
}

/// An endpoint is `tcp/HOST:PORT` (the only link this build carries; docs/network.md).
pub fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let Some(addr) = endpoint.strip_prefix("tcp/") else {
        return Err(format!(
            "endpoint `{endpoint}` is not tcp/HOST:PORT (the build carries Zenoh's TCP link only)"
        ));
    };
    match addr.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(()),
        _ => Err(format!(
            "endpoint `{endpoint}` is not tcp/HOST:PORT (e.g. tcp/192.168.1.5:7447)"
        )),
    }
}
