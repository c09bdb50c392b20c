//! The simulated garment: register-level device models, the shared Tier-2 bus and bridge, and
//! scripted motion with ground truth. Filled in by issue 3; nothing here works yet.
#![cfg_attr(not(feature = "std"), no_std)]
