//! Where the pipeline's output goes. One [`Fanout`] implements the pipeline's `Sink`: it turns
//! each event into its recorded messages, serialises each once, and hands the same bytes to
//! every [`Outlet`]; the outlets are peers:
//!
//! - [`mcap_file`] — the MCAP recording;
//! - [`live`] — the Foxglove WebSocket live view (and its `npose` service);
//! - [`vmc`] (with [`unity`]) — the body as VMC bundles over OSC/UDP;
//! - [`zenoh`] (feature `zenoh`) — the suit published through Zenoh;
//! - [`status`] — the terminal's status line.
//!
//! Every network peer is best effort: it never blocks the pipeline, and its failures are
//! counted, never returned as errors of the recording.

pub mod fanout;
pub mod live;
pub mod mcap_file;
pub mod outlet;
pub mod status;
pub mod unity;
pub mod vmc;
pub mod zenoh;

pub use fanout::Fanout;
pub use outlet::{Channel, Outlet, Stamped};
