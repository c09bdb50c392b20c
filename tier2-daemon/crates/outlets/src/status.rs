//! The live one-line status on stderr: per sensor its rate, losses, faults and compass frame,
//! drawn from the pipeline's diagnostics (a peer of the fan-out like any other).
//! On a terminal the line is redrawn in place; otherwise it is logged every few seconds.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use tier2_pipeline::{Diagnostics, Event, SinkError};
use tier2_recording::writer::RecordingSummary;

/// Renders the status line at a bounded rate.
pub struct StatusLine {
    tty: bool,
    every: Duration,
    last: Option<Instant>,
    drawn: bool,
}

impl Default for StatusLine {
    fn default() -> Self {
        StatusLine::new()
    }
}

impl StatusLine {
    /// Redraw twice a second on a terminal, log every 10 s otherwise.
    pub fn new() -> StatusLine {
        let tty = std::io::stderr().is_terminal();
        StatusLine {
            tty,
            every: if tty {
                Duration::from_millis(500)
            } else {
                Duration::from_secs(10)
            },
            last: None,
            drawn: false,
        }
    }

    /// Show the status if it is due.
    pub fn maybe_show(&mut self, diagnostics: &Diagnostics) {
        if self.last.is_some_and(|t| t.elapsed() < self.every) {
            return;
        }
        self.last = Some(Instant::now());
        let line = render(diagnostics);
        if self.tty {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[2K{line}");
            let _ = err.flush();
            self.drawn = true;
        } else {
            tracing::info!(status = %line, "status");
        }
    }

    /// End the in-place line so later output starts on a fresh one.
    pub fn finish(&mut self) {
        if self.drawn {
            eprintln!();
            self.drawn = false;
        }
    }
}

/// The status text: `id:segment rate/loss faults frame` per sensor, then link counters.
pub fn render(d: &Diagnostics) -> String {
    let mut parts = Vec::new();
    for s in &d.sensors {
        let faults: String = [
            ("accel", 'A'),
            ("gyro_a", 'a'),
            ("gyro_b", 'b'),
            ("compass", 'C'),
        ]
        .iter()
        .filter(|(name, _)| s.faults.iter().any(|f| f == name))
        .map(|(_, c)| *c)
        .collect();
        let frame = match s.frame.as_str() {
            "upright_sideways" => "S",
            "upright_front" => "U",
            _ => "L",
        };
        let short: String = s
            .segment
            .split('_')
            .filter_map(|w| w.chars().next())
            .collect();
        if s.packets == 0 {
            parts.push(format!("{}:{short} --", s.sensor));
        } else {
            parts.push(format!(
                "{}:{short} {:.0}Hz -{}{}{} {frame}",
                s.sensor,
                s.rate_hz,
                s.lost,
                if faults.is_empty() { "" } else { " !" },
                faults
            ));
        }
    }
    format!(
        "{} | pkts {} err {} drop {}B",
        parts.join(" | "),
        d.pipeline.packets,
        d.pipeline.decode_errors,
        d.bytes_dropped
    )
}

/// The status line as a peer of the fan-out: it redraws from the pipeline's diagnostics.
impl crate::Outlet for StatusLine {
    fn event(&mut self, event: &Event<'_>) -> Result<(), SinkError> {
        if let Event::Diagnostics(d) = event {
            self.maybe_show(d);
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<Option<RecordingSummary>, SinkError> {
        StatusLine::finish(&mut self);
        Ok(None)
    }
}
