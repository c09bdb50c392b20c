//! Calibration on the wearer from what a walking recording has (no N-pose): each sensor's
//! rotation to its segment's anatomical frame and its heading in one common frame.
//!
//! Anatomical frames are ISB's (Wu et al., J. Biomech. 35, 2002; 38, 2005): X anterior,
//! Y proximal (up the segment), Z to the wearer's right. From the data:
//! - Y: the map's `along` axis where it gives one, else the vertical of the standing window;
//! - knee and elbow Z: the hinge axis found while moving ([`super::hinge`]), signed so that
//!   the knee flexes (its flexion's 5th + 95th percentiles > 0) and the elbow's forearm swings
//!   forward in flexion (same rule);
//! - pelvis and torso X: the map's `front` axis, made perpendicular to Y.
//!
//! Headings (each 6-axis filter has its own): the pelvis' frame is the common one; the torso's
//! front is turned onto the pelvis' front at the standing window; a thigh (upper arm) is turned
//! so that its knee (elbow) axis lies along the pelvis' (torso's) right at the standing window
//! (feet and elbows point forward when standing); a shank (forearm) follows its thigh (upper
//! arm) through the hinge's heading fit.

use std::collections::BTreeMap;
use std::ops::Range;

use fusion::body::Segment;
use nalgebra::{Matrix3, Vector3};

use super::hinge::{fit_hinge, rz, Track};
use super::magnet::{relative_heading, RelativeHeading};
use super::map::{BodyPart, SensorEntry};

/// One segment's calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentCal {
    /// Columns X, Y, Z of the anatomical frame in sensor coordinates (a rotation, segment →
    /// sensor).
    pub mount: Matrix3<f64>,
    /// Heading ψ, rad: `Rz(ψ)` turns the sensor's filter frame onto the common frame.
    pub heading: f64,
}

/// A hinge fit's outcome, for the report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeReport {
    /// Heading of the distal sensor onto the proximal one, rad.
    pub heading: f64,
    /// Share of the relative rate along the axis.
    pub on_axis: f64,
    /// Flexion excursion (5th to 95th percentile), rad.
    pub excursion: f64,
    /// Whether the distal heading was taken from the magnetometers instead.
    pub from_field: bool,
}

/// The calibration of every mapped segment.
#[derive(Debug, Clone, Default)]
pub struct Calibration {
    /// By segment.
    pub segments: BTreeMap<BodyPart, SegmentCal>,
    /// The hinge fits, by distal segment.
    pub hinges: BTreeMap<BodyPart, HingeReport>,
    /// The field's verdict on each limb's proximal heading relative to its root (used when
    /// consistent), by proximal segment.
    pub magnetic: BTreeMap<BodyPart, RelativeHeading>,
}

/// A sensor's input to the calibration.
pub struct Input<'a> {
    /// Its map entry.
    pub entry: &'a SensorEntry,
    /// Its orientations and gyro.
    pub track: &'a Track,
    /// Its magnetometer, sensor frame, per sample (any unit), if it has one.
    pub mag: Option<&'a [Option<Vector3<f64>>]>,
}

/// Unit `v` made perpendicular to unit `axis` (`None` when they are nearly parallel).
fn perpendicular(v: Vector3<f64>, axis: Vector3<f64>) -> Option<Vector3<f64>> {
    let p = v - axis * v.dot(&axis);
    (p.norm() > 0.2).then(|| p.normalize())
}

/// The 5th + 95th percentile of `x` (finite values); > 0 when the series goes further up
/// than down from zero.
pub fn skew_sign(x: &[f64]) -> f64 {
    tails(x).map_or(0.0, |(lo, hi)| lo + hi)
}

/// The 5th and 95th percentiles of the finite values of `x`.
fn tails(x: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = x.iter().copied().filter(|a| a.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    Some((at(0.05), at(0.95)))
}

/// Least flexion excursion (5th to 95th percentile) over the recording under which the hinge
/// fit's relative heading is taken over the magnetometers': 30°, half a walking knee's
/// (Perry, Gait Analysis, 1992: ~60° in swing), twice a walking elbow's. A-priori.
pub const MIN_HINGE_EXCURSION: f64 = 30.0 * std::f64::consts::PI / 180.0;

/// The 95th less the 5th percentile of `x` (finite values), 0 when empty.
pub fn excursion(x: &[f64]) -> f64 {
    tails(x).map_or(0.0, |(lo, hi)| hi - lo)
}

/// Signed sagittal angle of the distal long axis `yd` in a proximal frame (X anterior, Y up):
/// positive when the distal segment's far end moves anterior (hip, elbow flexion).
pub fn forward_angle(x: &Vector3<f64>, y: &Vector3<f64>, yd: &Vector3<f64>) -> f64 {
    (-yd.dot(x)).atan2(yd.dot(y))
}

struct Ctx<'a> {
    inputs: BTreeMap<BodyPart, &'a Input<'a>>,
    standing: Range<usize>,
}

impl Ctx<'_> {
    /// The vertical, in sensor coordinates, over the standing window.
    fn rest_up(&self, p: BodyPart) -> Vector3<f64> {
        let t = self.inputs[&p].track;
        let s: Vector3<f64> = self
            .standing
            .clone()
            .map(|i| t.r[i].row(2).transpose())
            .sum();
        s.normalize()
    }

    /// Sensor → own earth at the middle of the standing window.
    fn rest_r(&self, p: BodyPart) -> Matrix3<f64> {
        let mid = (self.standing.start + self.standing.end) / 2;
        self.inputs[&p].track.r[mid]
    }

    /// The segment's long axis in sensor coordinates.
    fn long(&self, p: BodyPart) -> Vector3<f64> {
        self.inputs[&p]
            .entry
            .along
            .unwrap_or_else(|| self.rest_up(p))
    }

    /// `b`'s heading relative to `a`'s from their magnetometers, if both have one.
    fn field_heading(&self, a: BodyPart, b: BodyPart) -> Option<RelativeHeading> {
        let (ia, ib) = (self.inputs.get(&a)?, self.inputs.get(&b)?);
        relative_heading(&ia.track.r, ia.mag?, &ib.track.r, ib.mag?)
    }

    /// Frame with Y = long axis and X from `front` (pelvis, torso), else any perpendicular.
    fn trunk_frame(&self, p: BodyPart) -> (Matrix3<f64>, bool) {
        let y = self.long(p);
        let (x, known) = match self.inputs[&p]
            .entry
            .front
            .and_then(|f| perpendicular(f, y))
        {
            Some(x) => (x, true),
            None => (any_perpendicular(y), false),
        };
        (Matrix3::from_columns(&[x, y, x.cross(&y)]), known)
    }
}

fn any_perpendicular(y: Vector3<f64>) -> Vector3<f64> {
    perpendicular(Vector3::x(), y).unwrap_or_else(|| perpendicular(Vector3::y(), y).unwrap())
}

/// Horizontal angle from `from` to `to` (earth vectors), rad.
fn heading_between(from: Vector3<f64>, to: Vector3<f64>) -> f64 {
    (from.x * to.y - from.y * to.x).atan2(from.x * to.x + from.y * to.y)
}

/// Calibrate every mapped segment. `standing` is the standing window.
pub fn calibrate(inputs: &[Input<'_>], standing: Range<usize>) -> Calibration {
    let ctx = Ctx {
        inputs: inputs.iter().map(|i| (i.entry.part, i)).collect(),
        standing,
    };
    let mut cal = Calibration::default();
    let g = BodyPart::Garment;
    // Trunk: pelvis is the common frame; the torso's front onto the pelvis' front.
    let mut front_known = BTreeMap::new();
    for p in [BodyPart::Pelvis, g(Segment::Torso)] {
        if ctx.inputs.contains_key(&p) {
            let (mount, known) = ctx.trunk_frame(p);
            front_known.insert(p, known);
            cal.segments.insert(
                p,
                SegmentCal {
                    mount,
                    heading: 0.0,
                },
            );
        }
    }
    let front_earth = |cal: &Calibration, p: BodyPart| -> Option<Vector3<f64>> {
        let c = cal.segments.get(&p)?;
        front_known[&p].then(|| rz(c.heading) * ctx.rest_r(p) * c.mount.column(0))
    };
    if let (Some(pf), Some(tf)) = (
        front_earth(&cal, BodyPart::Pelvis),
        front_earth(&cal, g(Segment::Torso)),
    ) {
        cal.segments.get_mut(&g(Segment::Torso)).unwrap().heading = heading_between(tf, pf);
    }
    // Limbs: (root, proximal, distal, the distal segment flexes backward: knee).
    let chains = [
        (
            BodyPart::Pelvis,
            Segment::LeftThigh,
            Segment::LeftShin,
            true,
        ),
        (
            BodyPart::Pelvis,
            Segment::RightThigh,
            Segment::RightShin,
            true,
        ),
        (
            g(Segment::Torso),
            Segment::LeftUpperArm,
            Segment::LeftForearm,
            false,
        ),
        (
            g(Segment::Torso),
            Segment::RightUpperArm,
            Segment::RightForearm,
            false,
        ),
    ];
    for (root, prox, dist, knee) in chains {
        let (pp, dp) = (g(prox), g(dist));
        if !ctx.inputs.contains_key(&pp) {
            continue;
        }
        let y_p = ctx.long(pp);
        let mut prox_cal = SegmentCal {
            mount: {
                let x = any_perpendicular(y_p);
                Matrix3::from_columns(&[x, y_p, x.cross(&y_p)])
            },
            heading: 0.0,
        };
        let fit = ctx.inputs.get(&dp).and_then(|d| {
            fit_hinge(ctx.inputs[&pp].track, d.track, ctx.long(dp)).map(|f| (f, d.track))
        });
        let Some((fit, dtrack)) = fit else {
            cal.segments.insert(pp, prox_cal);
            if ctx.inputs.contains_key(&dp) {
                let y = ctx.long(dp);
                let x = any_perpendicular(y);
                let mount = Matrix3::from_columns(&[x, y, x.cross(&y)]);
                cal.segments.insert(
                    dp,
                    SegmentCal {
                        mount,
                        heading: 0.0,
                    },
                );
            }
            continue;
        };
        cal.hinges.insert(
            dp,
            HingeReport {
                heading: fit.heading,
                on_axis: fit.on_axis,
                excursion: 0.0,
                from_field: false,
            },
        );
        let y_d = ctx.long(dp);
        let frame = |z: Vector3<f64>| -> Matrix3<f64> {
            let y = perpendicular(y_p, z).unwrap_or_else(|| any_perpendicular(z));
            Matrix3::from_columns(&[y.cross(&z), y, z])
        };
        // Sign of the axis: flexion is the larger excursion (knees flex backward, elbows
        // forward; Perry, Gait Analysis, 1992: the knee barely hyperextends in gait).
        let mut z = fit.axis;
        let ptrack = ctx.inputs[&pp].track;
        let turn = rz(fit.heading);
        let flex: Vec<f64> = (0..ptrack.r.len())
            .map(|i| {
                let m = ptrack.r[i] * frame(z);
                let yd = turn * dtrack.r[i] * y_d;
                let a = forward_angle(&m.column(0).into(), &m.column(1).into(), &yd);
                if knee {
                    -a
                } else {
                    a
                }
            })
            .collect();
        if skew_sign(&flex) < 0.0 {
            z = -z;
        }
        // The distal heading relative to the proximal: the hinge fit's where the hinge moved
        // enough to define it, else the field's where it is one field (an elbow in walking
        // bends by ~15°: its axis is found, its heading about the long axis barely is).
        let dist_field = ctx.field_heading(pp, dp);
        let dist_heading =
            match dist_field.filter(|f| f.consistent() && excursion(&flex) < MIN_HINGE_EXCURSION) {
                Some(f) => f.heading,
                None => fit.heading,
            };
        if let Some(h) = cal.hinges.get_mut(&dp) {
            h.excursion = excursion(&flex);
            h.from_field = dist_heading != fit.heading;
        }
        let turn = rz(dist_heading);
        prox_cal.mount = frame(z);
        // Proximal heading: from the field where it is one field for root and limb, else its
        // hinge axis along the root's right at the standing window.
        let field = ctx.field_heading(root, pp);
        if let Some(f) = field {
            cal.magnetic.insert(pp, f);
        }
        if let Some(rc) = cal.segments.get(&root).filter(|_| front_known[&root]) {
            let right = rz(rc.heading) * ctx.rest_r(root) * rc.mount.column(2);
            let anchor = heading_between(ctx.rest_r(pp) * z, right);
            prox_cal.heading = match field.filter(RelativeHeading::consistent) {
                Some(f) => rc.heading + f.heading,
                None => anchor,
            };
            if let Some(f) = field {
                tracing::info!(
                    segment = pp.name(),
                    anchor_deg = anchor.to_degrees(),
                    field_deg = (rc.heading + f.heading).to_degrees(),
                    spread_deg = f.spread.to_degrees(),
                    dip_diff_deg = f.dip_diff.to_degrees(),
                    used = f.consistent(),
                    "heading from the field"
                );
            }
        }
        // Distal frame: Y its long axis, Z the hinge axis carried over at the standing window.
        let z_d = ctx.rest_r(dp).transpose() * turn.transpose() * ctx.rest_r(pp) * z;
        let z_d = perpendicular(z_d, y_d).unwrap_or_else(|| any_perpendicular(y_d));
        let dist_cal = SegmentCal {
            mount: Matrix3::from_columns(&[y_d.cross(&z_d), y_d, z_d]),
            heading: prox_cal.heading + dist_heading,
        };
        cal.segments.insert(pp, prox_cal);
        cal.segments.insert(dp, dist_cal);
    }
    cal
}
