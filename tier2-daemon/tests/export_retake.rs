//! `tier2 export` applies the alignments a recording carries: a recording whose N-pose was
//! re-taken mid-way exports, from the re-take on, the segments the daemon recorded with the new
//! alignment, and before it those of the alignment it started with.

use nalgebra::{UnitQuaternion, Vector3};
use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::Pipeline;
use tier2_recording::reader::{self, Want};
use tier2_recording::writer::Recorder;
use tier2_sim::simulate::MotionChoice;

#[test]
fn export_uses_the_re_taken_alignment_from_its_time_on() {
    let dir = std::env::temp_dir().join(format!("tier2-export-retake-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mcap, csv) = (dir.join("retake.mcap"), dir.join("retake.csv"));
    // Square boards on a wearer standing with the arms 8° out and the elbows 10° bent (sim-bus
    // `StillPose`): the re-taken N-pose turns the arms' alignment by 8–13°.
    let reads = tests::garment_reads(MotionChoice::Still, 5, 7.0).unwrap();
    let mut pipeline = Pipeline::new(SuitConfig::default(), 1);
    let mut out = tier2_outlets::Fanout::recording(Recorder::create(&mcap).unwrap());
    let mut retaken = None;
    for chunk in &reads {
        pipeline.feed(chunk, &mut out).unwrap();
        if retaken.is_none() && chunk.t_host_ns > 4_000_000_000 {
            // Forced: the pose is no N-pose (elbows bent); what matters here is the change.
            retaken = Some(pipeline.retake_npose("test", true, &mut out).unwrap());
        }
    }
    println!("{}", retaken.unwrap());
    pipeline.finish(&mut out).unwrap();
    out.finish().unwrap();

    let want = Want {
        orientation: true,
        calibration: true,
        ..Want::default()
    };
    let rec = reader::read(&mcap, want).unwrap();
    assert_eq!(rec.calibration.len(), 2, "{:?}", rec.calibration);
    let retake_ns = rec.calibration[1].t_ns;
    let arm = rec.calibration[1].sensors[&1];
    assert!(arm.angle().to_degrees() > 4.0, "{arm:?}");

    let frames = tier2_tools::export::export(
        tier2_tools::export::ExportFormat::Csv,
        &mcap,
        &csv,
        None,
        false,
        None,
    )
    .unwrap()
    .segments
    .len();
    assert!(frames > 300, "{frames}");
    // The frames count from the first estimate.
    let t0 = rec
        .orientation
        .values()
        .map(|t| t.samples[0].t_ns)
        .min()
        .unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let qw = header.iter().position(|h| *h == "qw").unwrap();
    let (mut before, mut after) = (0, 0);
    for row in text.lines().skip(1) {
        let c: Vec<&str> = row.split(',').collect();
        let sensor: u8 = c[2].parse().unwrap();
        let t_ns = t0 + (c[0].parse::<f64>().unwrap() * 1e9).round() as u64;
        let q: Vec<f32> = c[qw..qw + 4].iter().map(|v| v.parse().unwrap()).collect();
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
        let limb = q * Vector3::x();
        // Within 30 ms of the re-take the frame may hold an estimate made either side of it.
        if t_ns.abs_diff(retake_ns) < 30_000_000 {
            continue;
        }
        // The limb the daemon recorded with its alignment in force, from the estimates
        // around the frame (the wearer stands still: they agree to hundredths of a degree).
        let track = &rec.orientation[&sensor].samples;
        let off = track
            .iter()
            .filter(|s| s.t_ns.abs_diff(t_ns) < 40_000_000)
            .map(|s| limb.angle(&Vector3::from(s.limb)).to_degrees())
            .fold(f32::INFINITY, f32::min);
        assert!(
            off < 0.2,
            "sensor {sensor} at {t_ns}: {off}° from the recorded limb"
        );
        if t_ns > retake_ns {
            after += 1;
        } else {
            before += 1;
        }
    }
    assert!(before > 1500 && after > 1500, "{before} / {after} rows");
    let _ = std::fs::remove_dir_all(&dir);
}
