//! The peers a command adds to its fan-out from its flags and the suit's `[network]`: the live
//! view (with its `npose` service on the command's control queue), VMC and Zenoh. A peer only
//! receives; none paces the source.

use anyhow::Result;
use tier2_outlets::live::LiveServer;
use tier2_outlets::Fanout;
use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::control::ControlQueue;

use crate::cli::ZenohArgs;

/// The flags that name peers.
#[derive(Debug, Clone, Copy)]
pub struct PeerArgs<'a> {
    /// `--live ADDR:PORT`.
    pub live: Option<&'a str>,
    /// `--live-allow-remote`.
    pub live_allow_remote: bool,
    /// `--vmc HOST:PORT` (else `[network] vmc`).
    pub vmc: Option<&'a str>,
    /// `--zenoh …` (else `[network] zenoh`).
    pub zenoh: &'a ZenohArgs,
}

/// What runs beside the fan-out while the command does (the live server's threads, the Zenoh
/// worker); [`Peers::finish`] ends them after the fan-out is finished.
pub struct Peers {
    /// The live server, if `--live`.
    pub live: Option<LiveServer>,
    #[cfg(feature = "zenoh")]
    zenoh: Option<tier2_outlets::zenoh::publish::SuitPublisher>,
}

impl Peers {
    /// Drain the Zenoh queue (bounded) and stop the live server.
    pub fn finish(self) {
        #[cfg(feature = "zenoh")]
        tier2_outlets::zenoh::publish::finish(self.zenoh);
        drop(self.live);
    }

    /// True when a peer is attached that a person or program watches as it happens.
    pub fn any(&self) -> bool {
        #[cfg(feature = "zenoh")]
        if self.zenoh.is_some() {
            return true;
        }
        self.live.is_some()
    }
}

/// Add the peers `args` and `config` name to `fanout`; the live view's `npose` calls go to
/// `controls`.
pub fn attach(
    fanout: &mut Fanout,
    config: &SuitConfig,
    args: PeerArgs<'_>,
    controls: &ControlQueue,
) -> Result<Peers> {
    let live = LiveServer::serve(args.live, args.live_allow_remote, fanout)?;
    if let Some(l) = &live {
        l.offer_npose(controls.controls());
    }
    if let Some(sink) = tier2_outlets::vmc::open(args.vmc, &config.network)? {
        tracing::info!(target = %sink.target(), "sending VMC");
        fanout.add(Box::new(sink));
    }
    #[cfg(feature = "zenoh")]
    {
        let zenoh = tier2_outlets::zenoh::publish::attach(args.zenoh.parts(), config, fanout)?;
        Ok(Peers { live, zenoh })
    }
    #[cfg(not(feature = "zenoh"))]
    {
        if args.zenoh.is_given() || config.network.zenoh.is_some() {
            anyhow::bail!("{}", without_zenoh("--zenoh (or [network] zenoh)"));
        }
        Ok(Peers { live })
    }
}

/// What a build without the `zenoh` feature answers when asked for Zenoh.
pub fn without_zenoh(what: &str) -> String {
    format!(
        "{what} needs Zenoh, and this tier2 was built without it: build it with \
         `cargo build --release -p tier2-daemon --features zenoh` (docs/network.md)"
    )
}
