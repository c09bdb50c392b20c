//! `tier2 simulate` (being written).
use anyhow::Result;

use crate::cli::SimulateArgs;

/// Run `tier2 simulate`.
pub fn simulate_command(_args: &SimulateArgs) -> Result<()> {
    anyhow::bail!("simulate is not built yet")
}
