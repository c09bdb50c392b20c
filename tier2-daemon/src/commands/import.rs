//! `tier2 import`: the front end of [`tier2_tools::import`]. The joint angles go to a CSV;
//! the body goes through the same fan-out and recorder as `tier2 run` (per segment an
//! orientation topic, sensor id = segment index as in the default suit, and the scene,
//! transforms and joint-angle topics of the nine garment segments), so every reader of a
//! recording (export, plot, Foxglove) reads an import too. The recorded "boards" are virtual
//! boards square on their segments: the import's calibration is already undone.

use anyhow::{bail, Context, Result};
use fusion::body::{BodyDimensions, Segment};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use tier2_outlets::Fanout;
use tier2_pipeline::figure::{Figure, Segments};
use tier2_pipeline::tracker::Estimate;
use tier2_pipeline::{Event, Sink};
use tier2_recording::writer::Recorder;
use tier2_tools::import::{BodyPart, Imported};

use crate::cli::ImportArgs;

/// Bodies recorded per second: the figure moves smoothly at 50 Hz and the file stays a
/// quarter of the size of one body per 200-Hz sample.
pub const BODY_RATE_HZ: f64 = 50.0;

/// Run `tier2 import`.
pub fn import(args: &ImportArgs) -> Result<()> {
    if args.angles.is_none() && args.out.is_none() {
        bail!("nothing to write: give --angles CSV and/or --out MCAP");
    }
    let im = tier2_tools::import::import_command(&args.dir, &args.map, args.angles.as_deref())?;
    if let Some(out) = &args.out {
        let bodies = record(&im, out)?;
        tracing::info!(out = %out.display(), bodies, "recording written");
    }
    Ok(())
}

/// An anatomical frame (columns X anterior, Y proximal, Z right; ISB) as the segment frame of
/// `fusion::body` (limbs: x along the segment away from its proximal joint, z front; torso:
/// x up, z front; y = z × x), segment → world.
pub fn garment_frame(s: Segment, isb: &Matrix3<f64>) -> UnitQuaternion<f32> {
    let (x, y, z): (Vector3<f64>, Vector3<f64>, Vector3<f64>) = (
        isb.column(0).into(),
        isb.column(1).into(),
        isb.column(2).into(),
    );
    let m = if s == Segment::Torso {
        Matrix3::from_columns(&[y, z, x])
    } else {
        Matrix3::from_columns(&[-y, -z, x])
    };
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m.cast::<f32>()))
}

/// Write the body of `im` as an MCAP recording at `path`; returns the bodies written. The
/// world is turned so that the wearer faces north at the standing window (the pelvis' front,
/// or the torso's when there is no pelvis).
pub fn record(im: &Imported, path: &std::path::Path) -> Result<usize> {
    let mid = (im.standing.range.start + im.standing.range.end) / 2;
    let facing = [BodyPart::Pelvis, BodyPart::Garment(Segment::Torso)]
        .iter()
        .find_map(|p| im.segments.get(p))
        .map(|q| q[mid] * Vector3::x())
        .map(|f| f.y.atan2(f.x) - std::f64::consts::FRAC_PI_2)
        .unwrap_or(0.0);
    let world = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -facing);
    let recorder =
        Recorder::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut fanout = Fanout::recording(recorder);
    let mut figure = Figure::new(BodyDimensions::default());
    let step = ((1.0 / BODY_RATE_HZ) / im.period).round().max(1.0) as usize;
    let t0 = im.t.first().copied().unwrap_or(0.0);
    let mut bodies = 0;
    for i in (0..im.t.len()).step_by(step) {
        let mut segments: Segments = [None; 9];
        for s in Segment::ALL {
            if let Some(q) = im.segments.get(&BodyPart::Garment(s)) {
                let m = (world * q[i]).to_rotation_matrix().into_inner();
                segments[s.index()] = Some(garment_frame(s, &m));
            }
        }
        let t_ns = ((im.t[i] - t0).max(0.0) * 1e9) as u64;
        for s in Segment::ALL {
            let (Some(q), Some(sensor)) = (
                segments[s.index()],
                protocol::SensorId::new(s.index() as u8),
            ) else {
                continue;
            };
            let x = q * Vector3::x();
            let estimate = Estimate {
                t_ns,
                sensor,
                segment: s,
                board: q,
                segment_orientation: q,
                angles: fusion::FramedAngles {
                    angles: fusion::angles::quaternion_to_hpr(&q),
                    frame: protocol::CompassFrame::Level,
                },
                limb: [x.x, x.y, x.z],
                sample: None,
            };
            fanout
                .emit(Event::Estimate {
                    estimate: &estimate,
                    filter: "quaternion-6axis-smoothed",
                })
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        let body = figure.place(t_ns, &segments);
        fanout
            .emit(Event::Body(&body))
            .with_context(|| format!("cannot write {}", path.display()))?;
        bodies += 1;
    }
    fanout
        .finish()
        .with_context(|| format!("cannot finish {}", path.display()))?;
    Ok(bodies)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anatomical_frames_become_the_garments_rest_pose() {
        // Standing facing north: X north, Y up, Z east.
        let isb = Matrix3::from_columns(&[Vector3::y(), Vector3::z(), Vector3::x()]);
        for s in [Segment::Torso, Segment::LeftShin] {
            let got = garment_frame(s, &isb);
            let want = tier2_pipeline::figure::rest_orientation(s);
            assert!(got.angle_to(&want) < 1e-5, "{s:?}");
        }
    }
}
