//! `tier2 import`: the front end of [`tier2_tools::import`]; the joint angles as CSV.

use anyhow::{bail, Result};

use crate::cli::ImportArgs;

/// Run `tier2 import`.
pub fn import(args: &ImportArgs) -> Result<()> {
    if args.angles.is_none() && args.out.is_none() {
        bail!("nothing to write: give --angles CSV and/or --out MCAP");
    }
    let im = tier2_tools::import::import_command(&args.dir, &args.map, args.angles.as_deref())?;
    if let Some(out) = &args.out {
        let _ = (out, &im);
        bail!("--out (the MCAP recording) is not written yet");
    }
    Ok(())
}
