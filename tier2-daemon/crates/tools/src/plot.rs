//! `tier2 plot FILE.mcap --out DIR [--at SECONDS,...]`: SVG figures in the manner of the
//! thesis' figs. 5.3–5.6, drawn with plotters' SVG backend (no fonts or system libraries).
//!
//! - `limb_<segment>.svg` per sensor: the x, y, z components (ENU) of the estimated limb
//!   vector over time, with the true ones dashed when the recording carries truth
//!   (`/truth/sensor/N/orientation`, simulated recordings), and below them the error angle
//!   between the two (sec. 5.3's measure, [`fusion::metrics::error_angle`]). A real recording
//!   has no truth: only the estimate is drawn.
//! - `stick_<t>s.svg` for each `--at` instant (default: a quarter, half and three quarters
//!   through): the stick figure from the front (east–up) and from the side (north–up), from the
//!   recording's `/body/scene` (the truth's `/truth/body/scene` beside it when present), or
//!   recomputed from the orientations ([`fusion::body::Body`]) when the scene was not recorded.

use fusion::body::{PerSegment, SEGMENT_COUNT};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use fusion::body::Body;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::alignments::Alignments;
use crate::progress::Progress;
use tier2_pipeline::config::SuitConfig;
use tier2_recording::reader::{self, OrientationTrack, Recording, SceneFrame, Want};

/// Size of a limb-vector figure, px.
pub const LIMB_FIGURE_SIZE: (u32, u32) = (1000, 700);
/// Size of a stick-figure figure, px.
pub const STICK_FIGURE_SIZE: (u32, u32) = (1000, 560);

type DrawResult<T> = std::result::Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn draw_err(path: &Path, e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("cannot draw {}: {e}", path.display())
}

/// The true sample at each estimate's time (truth is recorded at the estimates' times; the
/// nearest one is taken otherwise).
fn paired(
    est: &OrientationTrack,
    truth: Option<&OrientationTrack>,
) -> Vec<(f64, [f32; 3], Option<[f32; 3]>)> {
    let mut j = 0usize;
    est.samples
        .iter()
        .map(|e| {
            let t = truth.and_then(|tr| {
                let s = &tr.samples;
                if s.is_empty() {
                    return None;
                }
                while j + 1 < s.len() && s[j + 1].t_ns <= e.t_ns {
                    j += 1;
                }
                let best = if j + 1 < s.len()
                    && s[j + 1].t_ns.abs_diff(e.t_ns) < s[j].t_ns.abs_diff(e.t_ns)
                {
                    j + 1
                } else {
                    j
                };
                // Further than 100 ms apart is not the same instant.
                (s[best].t_ns.abs_diff(e.t_ns) < 100_000_000).then_some(s[best].limb)
            });
            (reader::secs(e.t_ns), e.limb, t)
        })
        .collect()
}

fn limb_figure(
    path: &Path,
    id: u8,
    est: &OrientationTrack,
    truth: Option<&OrientationTrack>,
) -> DrawResult<Option<(f64, f64)>> {
    // Non-finite vectors (a filter's refused state) are left out rather than drawn.
    let finite = |v: &[f32; 3]| v.iter().all(|x| x.is_finite());
    let pts: Vec<_> = paired(est, truth)
        .into_iter()
        .filter(|p| finite(&p.1))
        .map(|(t, e, tr)| (t, e, tr.filter(finite)))
        .collect();
    let t0 = pts.first().map_or(0.0, |p| p.0);
    let t1 = pts.last().map_or(1.0, |p| p.0).max(t0 + 1e-3);
    let has_truth = pts.iter().any(|p| p.2.is_some());
    let root = SVGBackend::new(path, LIMB_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let (upper, lower) = if has_truth {
        root.split_vertically(LIMB_FIGURE_SIZE.1 * 62 / 100)
    } else {
        (root.clone(), root.clone())
    };
    let title = format!(
        "sensor {id} ({}): limb vector, ENU{}",
        est.segment,
        if has_truth {
            " — estimate (solid) and truth (dashed)"
        } else {
            " — estimate (no truth recorded)"
        }
    );
    let mut chart = ChartBuilder::on(&upper)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(t0..t1, -1.05f64..1.05f64)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("component")
        .draw()?;
    let colors = [RED, RGBColor(0, 150, 0), BLUE];
    for (k, name) in ["x (east)", "y (north)", "z (up)"].iter().enumerate() {
        let c = colors[k];
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, f64::from(p.1[k]))),
                c.stroke_width(2),
            ))?
            .label(format!("{name} estimated"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        if has_truth {
            chart
                .draw_series(DashedLineSeries::new(
                    pts.iter()
                        .filter_map(|p| p.2.map(|t| (p.0, f64::from(t[k])))),
                    7,
                    5,
                    c.mix(0.7).stroke_width(1),
                ))?
                .label(format!("{name} true"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.mix(0.7)));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    let mut stats = None;
    if has_truth {
        let err: Vec<(f64, f64)> = pts
            .iter()
            .filter_map(|p| {
                let t = p.2?;
                let e = fusion::metrics::error_angle(p.1, t)?;
                Some((p.0, f64::from(e.to_degrees())))
            })
            .collect();
        let max = err.iter().map(|e| e.1).fold(0.0, f64::max);
        let rms = (err.iter().map(|e| e.1 * e.1).sum::<f64>() / err.len().max(1) as f64).sqrt();
        stats = Some((rms, max));
        let mut chart = ChartBuilder::on(&lower)
            .caption(
                format!("error angle: rms {rms:.2}°, max {max:.2}°"),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(t0..t1, 0f64..(max * 1.1).max(1.0))?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("error (°)")
            .draw()?;
        chart.draw_series(LineSeries::new(err, BLACK.stroke_width(1)))?;
    }
    root.present()?;
    Ok(stats)
}

/// A figure's lines (start, end) and torso outline, ENU.
struct Figure {
    lines: Vec<([f32; 3], [f32; 3])>,
}

fn figure_of(scene: &SceneFrame) -> Figure {
    let mut lines = scene.segments.clone();
    // The torso box's front-view outline: its four corners in the plane of its x and y axes.
    let [l, w, _] = scene.torso_size;
    let c = nalgebra::Vector3::from(scene.torso_center);
    let corner = |sx: f32, sy: f32| {
        let p = c + scene.torso * nalgebra::Vector3::new(sx * l / 2.0, sy * w / 2.0, 0.0);
        [p.x, p.y, p.z]
    };
    let k = [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ];
    for i in 0..4 {
        lines.push((k[i], k[(i + 1) % 4]));
    }
    Figure { lines }
}

fn nearest(frames: &[SceneFrame], t_ns: u64) -> Option<&SceneFrame> {
    frames.iter().min_by_key(|f| f.t_ns.abs_diff(t_ns))
}

/// The figure recomputed from orientations at `t_ns` (when no scene was recorded).
fn recomputed(
    tracks: &std::collections::BTreeMap<u8, OrientationTrack>,
    t_ns: u64,
    body: &Body,
    alignments: &Alignments,
) -> Option<SceneFrame> {
    let mut segs: PerSegment<Option<nalgebra::UnitQuaternion<f32>>> = [None; SEGMENT_COUNT];
    for (&id, track) in tracks {
        let seg = fusion::body::Segment::from_name(&track.segment)?;
        let s = track.samples.iter().min_by_key(|s| s.t_ns.abs_diff(t_ns))?;
        // The alignment in force then, N-pose re-takes included (as export takes it).
        segs[seg.index()] = Some(alignments.segment(id, s.t_ns, &s.board));
    }
    if segs.iter().all(|s| s.is_none()) {
        return None;
    }
    let f = tier2_pipeline::figure::stick_figure(body, &segs, nalgebra::Vector3::zeros());
    Some(SceneFrame {
        t_ns,
        segments: f.limbs.iter().map(|l| (l.start, l.end)).collect(),
        torso_center: f.torso_center,
        torso: f.torso_orientation,
        torso_size: f.torso_size,
    })
}

fn stick_panel(
    area: &DrawingArea<SVGBackend, Shift>,
    title: &str,
    axes: (usize, usize),
    labels: (&str, &str),
    figures: &[(&Figure, RGBColor, &str)],
) -> DrawResult<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(-1.3f32..1.3f32, -1.4f32..1.0f32)?;
    chart
        .configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .draw()?;
    for (fig, color, name) in figures {
        let c = *color;
        let mut first = true;
        for (a, b) in &fig.lines {
            let s = chart.draw_series(LineSeries::new(
                [(a[axes.0], a[axes.1]), (b[axes.0], b[axes.1])],
                c.stroke_width(3),
            ))?;
            if first {
                s.label(*name).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                });
                first = false;
            }
        }
        chart.draw_series(fig.lines.iter().flat_map(|(a, b)| {
            [
                Circle::new((a[axes.0], a[axes.1]), 3, c.filled()),
                Circle::new((b[axes.0], b[axes.1]), 3, c.filled()),
            ]
        }))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

fn stick_figure(path: &Path, t_s: f64, est: &Figure, truth: Option<&Figure>) -> DrawResult<()> {
    let root = SVGBackend::new(path, STICK_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("stick figure at t = {t_s:.2} s (m, from the torso centre)"),
        ("sans-serif", 22),
    )?;
    let (front, side) = root.split_horizontally(STICK_FIGURE_SIZE.0 / 2);
    // Truth underneath, the estimate drawn over it.
    let mut figs = Vec::new();
    if let Some(t) = truth {
        figs.push((t, RGBColor(40, 170, 70), "truth"));
    }
    figs.push((est, RGBColor(30, 80, 200), "estimate"));
    stick_panel(
        &front,
        "front (east–up)",
        (0, 2),
        ("east (m)", "up (m)"),
        &figs,
    )?;
    stick_panel(
        &side,
        "side (north–up)",
        (1, 2),
        ("north (m)", "up (m)"),
        &figs,
    )?;
    root.present()?;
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

/// Draw the figures of `input` into `out_dir`.
pub fn plot(
    input: &Path,
    out_dir: &Path,
    at: &[f64],
    config: Option<&PathBuf>,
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
        let stats =
            limb_figure(&path, id, track, rec.truth.get(&id)).map_err(|e| draw_err(&path, e))?;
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
        stick_figure(
            &path,
            t,
            &figure_of(&est),
            truth.as_ref().map(figure_of).as_ref(),
        )
        .map_err(|e| draw_err(&path, e))?;
        summary.files.push(path);
        progress.inc(1);
    }
    progress.finish();
    Ok(summary)
}
