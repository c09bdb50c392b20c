//! The live one-line status on stderr: per sensor its rate, losses, faults and compass frame.
//! On a terminal the line is redrawn in place; otherwise it is logged every few seconds.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use tier2_pipeline::Pipeline;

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
    pub fn maybe_show(&mut self, pipeline: &Pipeline) {
        if self.last.is_some_and(|t| t.elapsed() < self.every) {
            return;
        }
        self.last = Some(Instant::now());
        let line = render(pipeline);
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
pub fn render(p: &Pipeline) -> String {
    let mut parts = Vec::new();
    for t in p.trackers() {
        let h = t.health();
        let place = t.placement();
        let mut faults = String::new();
        for (on, c) in [
            (h.faults.accel, 'A'),
            (h.faults.gyro_a, 'a'),
            (h.faults.gyro_b, 'b'),
            (h.faults.compass, 'C'),
        ] {
            if on {
                faults.push(c);
            }
        }
        let frame = match h.frame {
            protocol::CompassFrame::Level => "L",
            protocol::CompassFrame::UprightSideways => "S",
            protocol::CompassFrame::UprightFront => "U",
        };
        let name = place.segment.name();
        let short: String = name.split('_').filter_map(|w| w.chars().next()).collect();
        if h.packets == 0 {
            parts.push(format!("{}:{short} --", place.id.get()));
        } else {
            parts.push(format!(
                "{}:{short} {:.0}Hz -{}{}{} {frame}",
                place.id.get(),
                h.rate_hz,
                h.lost,
                if faults.is_empty() { "" } else { " !" },
                faults
            ));
        }
    }
    let c = p.counters();
    format!(
        "{} | pkts {} err {} drop {}B",
        parts.join(" | "),
        c.packets,
        c.decode_errors,
        p.source_bytes_dropped
    )
}
