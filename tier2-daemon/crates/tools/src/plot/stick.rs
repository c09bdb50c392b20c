//! The stick-figure figure at one instant (thesis fig. 5.6): the figure where it stood in the
//! world, from the front (east–up) and the side (north–up), the floor and a head drawn, the
//! axes fitted to what is drawn at one scale both ways.

use std::collections::BTreeMap;
use std::ops::Range;

use fusion::body::{Body, PerSegment, Segment, SEGMENT_COUNT};
use nalgebra::{UnitQuaternion, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;
use tier2_recording::reader::{OrientationTrack, SceneFrame};

use super::draw::DrawResult;
use crate::alignments::Alignments;

/// Size of a stick-figure figure, px.
pub const STICK_FIGURE_SIZE: (u32, u32) = (1000, 560);
/// Radius of the head drawn over the neck, m (a nominal head: the garment has no sensor
/// there; Winter's head and neck, 0.182 H, is ~0.32 m for a 1.75-m wearer).
pub const HEAD_RADIUS: f32 = 0.11;
/// The head's centre above the top of the torso, along the torso's axis, m.
pub const HEAD_ABOVE_NECK: f32 = 0.21;
/// Room around what is drawn, m.
pub const MARGIN_M: f32 = 0.15;

/// What one figure draws: its lines (start, end) and its head (centre, radius), ENU, m.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    /// Limbs, the torso box's front outline and the neck.
    pub lines: Vec<([f32; 3], [f32; 3])>,
    /// The head: centre and radius.
    pub head: ([f32; 3], f32),
}

/// The figure a recorded (or recomputed) scene draws.
pub fn drawn(scene: &SceneFrame) -> Drawn {
    let mut lines = scene.segments.clone();
    // The torso box's front-view outline: its four corners in the plane of its x and y axes.
    let [l, w, _] = scene.torso_size;
    let c = Vector3::from(scene.torso_center);
    let at = |v: Vector3<f32>| {
        let p = c + scene.torso * v;
        [p.x, p.y, p.z]
    };
    let corner = |sx: f32, sy: f32| at(Vector3::new(sx * l / 2.0, sy * w / 2.0, 0.0));
    let k = [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ];
    for i in 0..4 {
        lines.push((k[i], k[(i + 1) % 4]));
    }
    // The torso's x axis runs up its length; the neck joins its top to the head.
    let head = at(Vector3::new(l / 2.0 + HEAD_ABOVE_NECK, 0.0, 0.0));
    lines.push((
        at(Vector3::new(l / 2.0, 0.0, 0.0)),
        at(Vector3::new(
            l / 2.0 + HEAD_ABOVE_NECK - HEAD_RADIUS,
            0.0,
            0.0,
        )),
    ));
    Drawn {
        lines,
        head: (head, HEAD_RADIUS),
    }
}

/// The recorded scene nearest `t_ns`.
pub fn nearest(frames: &[SceneFrame], t_ns: u64) -> Option<&SceneFrame> {
    frames.iter().min_by_key(|f| f.t_ns.abs_diff(t_ns))
}

/// The figure recomputed from orientations at `t_ns` (when no scene was recorded), standing on
/// the floor ([`tier2_pipeline::figure::Figure`]: placed from the legs when all nine segments
/// are known).
pub fn recomputed(
    tracks: &BTreeMap<u8, OrientationTrack>,
    t_ns: u64,
    body: &Body,
    alignments: &Alignments,
) -> Option<SceneFrame> {
    let mut segs: PerSegment<Option<UnitQuaternion<f32>>> = [None; SEGMENT_COUNT];
    for (&id, track) in tracks {
        let seg = Segment::from_name(&track.segment)?;
        let s = track.samples.iter().min_by_key(|s| s.t_ns.abs_diff(t_ns))?;
        // The alignment in force then, N-pose re-takes included (as export takes it).
        segs[seg.index()] = Some(alignments.segment(id, s.t_ns, &s.board));
    }
    if segs.iter().all(|s| s.is_none()) {
        return None;
    }
    let f = tier2_pipeline::figure::Figure::new(body.dims)
        .place(t_ns, &segs)
        .frame;
    Some(SceneFrame {
        t_ns,
        segments: f.limbs.iter().map(|l| (l.start, l.end)).collect(),
        torso_center: f.torso_center,
        torso: f.torso_orientation,
        torso_size: f.torso_size,
    })
}

/// A panel's axes: the extent of everything drawn in its two world axes (`axes`, ENU
/// indices) and the floor, with [`MARGIN_M`] around, widened so a metre is as long across as
/// up on a plotting area of `area` pixels.
pub fn panel_axes(
    figures: &[&Drawn],
    axes: (usize, usize),
    area: (u32, u32),
) -> (Range<f32>, Range<f32>) {
    let (mut x, mut y) = ((f32::MAX, f32::MIN), (0.0f32, 0.0f32)); // y: the floor, 0
    let mut take = |p: [f32; 3], r: f32| {
        x = (x.0.min(p[axes.0] - r), x.1.max(p[axes.0] + r));
        y = (y.0.min(p[axes.1] - r), y.1.max(p[axes.1] + r));
    };
    for f in figures {
        for (a, b) in &f.lines {
            take(*a, 0.0);
            take(*b, 0.0);
        }
        take(f.head.0, f.head.1);
    }
    if x.0 > x.1 {
        x = (-0.5, 0.5);
    }
    let (mut x, mut y) = (
        (x.0 - MARGIN_M, x.1 + MARGIN_M),
        (y.0 - MARGIN_M, y.1 + MARGIN_M),
    );
    let per_px = ((x.1 - x.0) / area.0 as f32).max((y.1 - y.0) / area.1 as f32);
    let widen = |r: &mut (f32, f32), px: u32| {
        let extra = per_px * px as f32 - (r.1 - r.0);
        r.0 -= extra / 2.0;
        r.1 += extra / 2.0;
    };
    widen(&mut x, area.0);
    widen(&mut y, area.1);
    (x.0..x.1, y.0..y.1)
}

/// The plotting area of one panel, px: the panel less its margin, labels and caption (the
/// sizes `stick_panel` builds with).
fn plotting_area(panel: (u32, u32)) -> (u32, u32) {
    (panel.0 - 2 * 12 - 48, panel.1 - 2 * 12 - 36 - 24)
}

fn stick_panel(
    area: &DrawingArea<SVGBackend, Shift>,
    title: &str,
    axes: (usize, usize),
    labels: (&str, &str),
    figures: &[(&Drawn, RGBColor, &str)],
) -> DrawResult<()> {
    let drawn: Vec<&Drawn> = figures.iter().map(|f| f.0).collect();
    let (xr, yr) = panel_axes(&drawn, axes, plotting_area(area.dim_in_pixel()));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(xr.clone(), yr)?;
    chart
        .configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .draw()?;
    let grey = RGBColor(120, 120, 120);
    chart
        .draw_series(LineSeries::new(
            [(xr.start, 0.0), (xr.end, 0.0)],
            grey.stroke_width(2),
        ))?
        .label("floor")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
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
        // The head as a polygon in world units (a pixel radius would not scale with the axes).
        let ([hx, hy], r) = ([fig.head.0[axes.0], fig.head.0[axes.1]], fig.head.1);
        chart.draw_series(LineSeries::new(
            (0..=36).map(|i| {
                let a = i as f32 * std::f32::consts::TAU / 36.0;
                (hx + r * a.cos(), hy + r * a.sin())
            }),
            c.stroke_width(3),
        ))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Draw the figure at `t_s` (the truth's beside it, if any) as SVG into `svg`.
pub fn stick_figure(
    svg: &mut String,
    t_s: f64,
    est: &Drawn,
    truth: Option<&Drawn>,
) -> DrawResult<()> {
    let root = SVGBackend::with_string(svg, STICK_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("stick figure at t = {t_s:.2} s (world, m; floor at 0)"),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn standing(at: [f32; 3]) -> Drawn {
        let body = Body::default();
        let f = tier2_pipeline::figure::Figure::new(body.dims).place(
            0,
            &core::array::from_fn(|s| {
                Some(tier2_pipeline::figure::rest_orientation(Segment::ALL[s]))
            }),
        );
        let mut d = drawn(&SceneFrame {
            t_ns: 0,
            segments: f.frame.limbs.iter().map(|l| (l.start, l.end)).collect(),
            torso_center: f.frame.torso_center,
            torso: f.frame.torso_orientation,
            torso_size: f.frame.torso_size,
        });
        let shift = |p: &mut [f32; 3]| (0..3).for_each(|k| p[k] += at[k]);
        for (a, b) in &mut d.lines {
            shift(a);
            shift(b);
        }
        shift(&mut d.head.0);
        d
    }

    #[test]
    fn the_axes_hold_the_floor_the_head_and_a_figure_far_across_the_room() {
        let area = (400, 450);
        for at in [[0.0, 0.0, 0.0], [6.5, -3.0, 0.0]] {
            let f = standing(at);
            for axes in [(0, 2), (1, 2)] {
                let (x, y) = panel_axes(&[&f], axes, area);
                let inside = |p: [f32; 3], r: f32| {
                    x.start <= p[axes.0] - r
                        && p[axes.0] + r <= x.end
                        && y.start <= p[axes.1] - r
                        && p[axes.1] + r <= y.end
                };
                assert!(f
                    .lines
                    .iter()
                    .all(|(a, b)| inside(*a, 0.0) && inside(*b, 0.0)));
                assert!(
                    inside(f.head.0, f.head.1),
                    "head {:?} outside {x:?} {y:?}",
                    f.head
                );
                assert!(y.start < 0.0, "the floor is drawn");
                // One scale both ways.
                let (sx, sy) = ((x.end - x.start) / 400.0, (y.end - y.start) / 450.0);
                assert!((sx - sy).abs() < 1e-5 * sx, "{sx} m/px across, {sy} up");
                // The head's top, ~1.9 m, is in the figure (the old fixed axes ended at 1 m).
                assert!(f.head.0[2] + f.head.1 > 1.6);
            }
        }
    }
}
