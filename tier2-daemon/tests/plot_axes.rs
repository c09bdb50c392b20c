//! `tier2 plot`'s stick figures fit their data (issue 27): every joint it draws, read back from
//! the SVG as the browser or Blender would place it, lies inside its panel's axes — standing
//! still and ten metres into a walk — where the fixed axes of before cut off everything above
//! 1 m. Plotters pins a point outside the axes to their edge, so a point on the edge is one
//! that did not fit.

use std::path::Path;

mod common;
use common::{ok, s, tools_dir, walk_recording};

/// Pixel rectangle: left, top, right, bottom.
type Rect = (f64, f64, f64, f64);

fn attr(tag: &str, name: &str) -> Option<String> {
    let k = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    Some(tag[k..k + tag[k..].find('"')?].to_string())
}

fn tags<'a>(svg: &'a str, name: &str) -> Vec<&'a str> {
    svg.match_indices(&format!("<{name} "))
        .map(|(i, _)| &svg[i..i + svg[i..].find('>').unwrap()])
        .collect()
}

/// The plotting areas: each panel's axes are two black polylines, the y axis (vertical) and
/// the x axis (horizontal), meeting at the lower left corner.
fn plotting_areas(svg: &str) -> Vec<Rect> {
    let mut vertical = Vec::new();
    let mut horizontal = Vec::new();
    for t in tags(svg, "polyline") {
        if attr(t, "stroke").as_deref() != Some("#000000") {
            continue;
        }
        let pts: Vec<(f64, f64)> = attr(t, "points")
            .unwrap()
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        if pts.len() != 2 {
            continue;
        }
        let (a, b) = (pts[0], pts[1]);
        if a.0 == b.0 && (a.1 - b.1).abs() > 200.0 {
            vertical.push((a.0, a.1.min(b.1), a.1.max(b.1)));
        } else if a.1 == b.1 && (a.0 - b.0).abs() > 200.0 {
            horizontal.push((a.1, a.0.min(b.0), a.0.max(b.0)));
        }
    }
    vertical
        .iter()
        .map(|&(x, top, bottom)| {
            let right = horizontal
                .iter()
                .filter(|h| (h.1 - x).abs() <= 2.0)
                .map(|h| h.2)
                .fold(x, f64::max);
            (x, top, right, bottom)
        })
        .collect()
}

/// The joints drawn: the filled circles in the figures' colours.
fn joints(svg: &str) -> Vec<(f64, f64)> {
    tags(svg, "circle")
        .into_iter()
        .filter(|t| matches!(attr(t, "fill").as_deref(), Some("#1E50C8" | "#28AA46")))
        .map(|t| {
            let n = |k| attr(t, k).unwrap().parse::<f64>().unwrap();
            (n("cx"), n("cy"))
        })
        .collect()
}

fn check(svg_path: &Path) {
    let svg = std::fs::read_to_string(svg_path).unwrap();
    let areas = plotting_areas(&svg);
    assert_eq!(
        areas.len(),
        2,
        "{}: front and side panels",
        svg_path.display()
    );
    let joints = joints(&svg);
    // Eight limbs' lines, four of the torso's outline and the neck, two ends each, two
    // figures, two panels.
    assert_eq!(
        joints.len(),
        2 * 2 * 2 * (8 + 4 + 1),
        "{}",
        svg_path.display()
    );
    for p in &joints {
        let inside = areas
            .iter()
            .any(|a| a.0 < p.0 && p.0 < a.2 && a.1 < p.1 && p.1 < a.3);
        assert!(
            inside,
            "{}: a joint drawn at {p:?} is on or outside the axes {areas:?}",
            svg_path.display()
        );
    }
    assert!(svg.contains("floor"), "the floor is drawn");
}

#[test]
fn stick_figures_standing_and_walking_lie_inside_their_axes() {
    let still = tools_dir().join("still.mcap");
    ok(&[
        "simulate",
        "--motion",
        "still",
        "--duration",
        "3",
        "--seed",
        "3",
        "--out",
        s(&still),
    ]);
    for (rec, at) in [(still.as_path(), "1.5"), (walk_recording(), "1,5,9.5")] {
        let out = tools_dir().join(format!(
            "axes-{}",
            rec.file_stem().unwrap().to_string_lossy()
        ));
        let listed = ok(&["plot", s(rec), "--out", s(&out), "--at", at]);
        let sticks: Vec<&str> = listed.lines().filter(|l| l.contains("stick_")).collect();
        assert_eq!(sticks.len(), at.split(',').count());
        for f in sticks {
            check(Path::new(f));
        }
    }
}
