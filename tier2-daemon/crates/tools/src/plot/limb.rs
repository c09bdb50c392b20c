//! The limb-vector figure of one sensor (thesis figs. 5.3–5.5): the estimated limb vector's
//! ENU components over time, the truth dashed beside them, and the error angle below.

use plotters::prelude::*;

use tier2_recording::reader::{self, OrientationTrack};

use super::draw::DrawResult;

/// Size of a limb-vector figure, px.
pub const LIMB_FIGURE_SIZE: (u32, u32) = (1000, 700);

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

pub(super) fn limb_figure(
    svg: &mut String,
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
    let root = SVGBackend::with_string(svg, LIMB_FIGURE_SIZE).into_drawing_area();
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
