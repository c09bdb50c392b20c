//! The suit on a network: what leaves the daemon for other programs while it records.
//!
//! - [`unity`]: our ENU world and segment frames in Unity's left-handed humanoid terms;
//! - [`vmc`]: the body as VMC protocol bundles over OSC/UDP (VSeeFace, VMC4U, SlimeVR's peers);
//! - [`keys`], [`publish`], [`describe`]: the suit through Zenoh — its key expressions and
//!   envelope, the publisher tapping the recording, the configuration a late joiner queries.
//!
//! Every sink here is best effort: it never blocks the pipeline, and its failures are counted,
//! never returned as errors of the recording.

pub mod describe;
pub mod keys;
pub mod publish;
pub mod unity;
pub mod vmc;
