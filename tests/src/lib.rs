//! Workspace integration tests live in `tests/tests/`; they reach across crates (sim → bytes →
//! decoder → fusion → MCAP, the QEMU firmware end to end). This library half holds what several
//! of them share: a real pseudo-terminal pair and the simulated garment's byte stream.

pub mod pty;
pub mod results;

use tier2_pipeline::source::Chunk;
use tier2_sim::simulate::{run_garment, MotionChoice};

/// The bridge output of `seconds` of the simulated garment (`motion`, `seed`), as timed reads.
pub fn garment_reads(motion: MotionChoice, seed: u64, seconds: f64) -> anyhow::Result<Vec<Chunk>> {
    let motion = motion
        .motion()
        .ok_or_else(|| anyhow::anyhow!("{} is not a motion", motion.name()))?;
    let mut reads = Vec::new();
    run_garment(&*motion, seed, seconds, &Default::default(), &mut |c, _| {
        reads.push(c.clone());
        Ok(())
    })?;
    Ok(reads)
}
