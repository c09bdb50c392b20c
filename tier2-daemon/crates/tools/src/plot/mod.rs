//! `tier2 plot FILE.mcap --out DIR [--at SECONDS,...]`: SVG figures in the manner of the
//! thesis' figs. 5.3–5.6, drawn with plotters' SVG backend (no fonts or system libraries).
//!
//! - `limb_<segment>.svg` per sensor: the x, y, z components (ENU) of the estimated limb
//!   vector over time, with the true ones dashed when the recording carries truth
//!   (`/truth/sensor/N/orientation`, simulated recordings), and below them the error angle
//!   between the two (sec. 5.3's measure, [`fusion::metrics::error_angle`]). A real recording
//!   has no truth: only the estimate is drawn.
//! - `stick_<t>s.svg` for each `--at` instant (default: a quarter, half and three quarters
//!   through): the stick figure where it stood in the world (m, floor at 0), from the front
//!   (east–up) and from the side (north–up), from the recording's `/body/scene` (the truth's
//!   `/truth/body/scene` beside it when present), or recomputed from the orientations
//!   ([`fusion::body::Body`]) when the scene was not recorded; the floor and a nominal head
//!   drawn, the axes fitted to the figures at one scale both ways ([`stick::panel_axes`]).

mod draw;
mod limb;
pub mod stick;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use fusion::body::Body;

use crate::alignments::Alignments;
use crate::progress::Progress;
use limb::limb_figure;
use stick::{drawn, nearest, recomputed, stick_figure};
use tier2_pipeline::config::SuitConfig;
use tier2_recording::reader::{self, Recording, Want};

pub use limb::LIMB_FIGURE_SIZE;
pub use stick::STICK_FIGURE_SIZE;

fn draw_err(path: &Path, e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("cannot draw {}: {e}", path.display())
}

/// Put a drawn figure at `path` through the safe-write path
/// ([`tier2_recording::atomic_file`]).
fn write_svg(path: &Path, svg: &str) -> Result<()> {
    let mut w = tier2_recording::atomic_file::Output::create(path)?;
    std::io::Write::write_all(&mut w, svg.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    w.commit()?;
    Ok(())
}

/// What `tier2 plot` wrote.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlotSummary {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Per sensor with truth: (id, rms, max) error angle, degrees.
    pub errors: Vec<(u8, f64, f64)>,
}

/// Draw the figures of `input` (of its suit `suit`, a studio's recording) into `out_dir`.
pub fn plot(
    input: &Path,
    out_dir: &Path,
    at: &[f64],
    config: Option<&PathBuf>,
    suit: Option<&str>,
) -> Result<PlotSummary> {
    let config = match config {
        Some(p) => SuitConfig::load(p)?,
        None => SuitConfig::default(),
    };
    if let Some(bad) = at.iter().find(|t| !t.is_finite()) {
        bail!("--at {bad} is not a time in seconds");
    }
    let mut rec: Recording = crate::progress::read_recording(
        input,
        Want {
            orientation: true,
            truth: true,
            scene: true,
            calibration: true,
            suit: suit.map(str::to_string),
            ..Want::default()
        },
    )?;
    crate::export::times_from_start(&mut rec);
    if rec.orientation.is_empty() {
        bail!(
            "{} has no /sensor/N/orientation messages: nothing to plot",
            input.display()
        );
    }
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let (first, last) = rec
        .orientation
        .values()
        .flat_map(|t| t.samples.first().zip(t.samples.last()))
        .fold((u64::MAX, 0u64), |(a, b), (f, l)| {
            (a.min(f.t_ns), b.max(l.t_ns))
        });
    let instants: Vec<f64> = if at.is_empty() {
        let (a, b) = (reader::secs(first), reader::secs(last));
        [0.25, 0.5, 0.75].iter().map(|f| a + f * (b - a)).collect()
    } else {
        at.to_vec()
    };
    let mut summary = PlotSummary::default();
    let progress = Progress::bar(
        (rec.orientation.len() + instants.len()) as u64,
        "drawing figures",
    );
    for (&id, track) in &rec.orientation {
        let path = out_dir.join(format!("limb_{}.svg", track.segment));
        let mut svg = String::new();
        let stats =
            limb_figure(&mut svg, id, track, rec.truth.get(&id)).map_err(|e| draw_err(&path, e))?;
        write_svg(&path, &svg)?;
        if let Some((rms, max)) = stats {
            summary.errors.push((id, rms, max));
        }
        summary.files.push(path);
        progress.inc(1);
    }
    let body = Body::new(config.body);
    let (alignments, truth_alignments) = (
        Alignments::of(&rec, &config),
        Alignments::of_truth(&rec, &config),
    );
    for &t in &instants {
        let t_ns = (t.max(0.0) * 1e9) as u64;
        let est = nearest(&rec.scene, t_ns)
            .cloned()
            .or_else(|| recomputed(&rec.orientation, t_ns, &body, &alignments))
            .with_context(|| format!("{}: no figure at {t} s", input.display()))?;
        let truth = nearest(&rec.truth_scene, t_ns)
            .cloned()
            .or_else(|| recomputed(&rec.truth, t_ns, &body, &truth_alignments));
        let path = out_dir.join(format!("stick_{t:.2}s.svg"));
        let mut svg = String::new();
        stick_figure(
            &mut svg,
            t,
            &drawn(&est),
            truth.as_ref().map(drawn).as_ref(),
        )
        .map_err(|e| draw_err(&path, e))?;
        write_svg(&path, &svg)?;
        summary.files.push(path);
        progress.inc(1);
    }
    progress.finish();
    Ok(summary)
}
