//! `tier2`: the Tier-2 daemon (filled in by issue 6).
fn main() {}
