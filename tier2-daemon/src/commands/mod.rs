//! The subcommands that wire a source to the pipeline to its peers, and the offline tools'
//! thin front ends; the work is in the library crates (`tier2_pipeline`, `tier2_recording`,
//! `tier2_outlets`, `tier2_tools`, `tier2_sim`).

pub mod bench;
pub mod import;
pub mod peers;
pub mod replay;
pub mod requests;
pub mod run;
pub mod simulate;
#[cfg(feature = "zenoh")]
pub mod studio;
