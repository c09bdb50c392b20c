//! The requests a live command takes from its terminal and the system: the line `npose` on
//! stdin (`npose force`: take the pose even if it is no N-pose) and the signal SIGUSR1, both
//! queued on the command's control queue
//! ([`tier2_pipeline::control`]) as the live view's service calls are.

use anyhow::Result;
use tier2_pipeline::control::{source, Controls};

/// Listen for N-pose requests on stdin and SIGUSR1. The threads are detached: the stdin reader
/// ends at end of input (a service's stdin is /dev/null), other lines get a warning.
pub fn listen(controls: Controls) -> Result<()> {
    let mut signals = signal_hook::iterator::Signals::new([signal_hook::consts::SIGUSR1])?;
    let on_signal = controls.clone();
    std::thread::Builder::new()
        .name("SIGUSR1".into())
        .spawn(move || {
            for _ in signals.forever() {
                on_signal.retake_npose(source::SIGNAL, false, None);
            }
        })?;
    std::thread::Builder::new()
        .name("stdin commands".into())
        .spawn(move || {
            use std::io::BufRead;
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                let words: Vec<&str> = line.split_whitespace().collect();
                match words[..] {
                    ["npose" | "n-pose"] => controls.retake_npose(source::STDIN, false, None),
                    ["npose" | "n-pose", "force"] => {
                        controls.retake_npose(source::STDIN, true, None)
                    }
                    [] => {}
                    _ => tracing::warn!(
                        "unknown command {:?} on stdin (known: npose, npose force)",
                        line.trim().chars().take(40).collect::<String>()
                    ),
                }
            }
        })?;
    Ok(())
}
