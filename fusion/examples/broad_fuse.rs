//! Run the thesis filter (with an emulated 10 Hz HMC6343) over one BROAD IMU CSV and write the
//! estimate in `broad_eval.py`'s format:
//!
//! ```text
//! python3 ../shared/bench/broad_eval.py run --data ../shared/data/broad \
//!   --cmd 'target/release/examples/broad_fuse {imu} {out} [--exact] [--no-kalman] [--compass-hz N]'
//! ```
//!
//! (`tier2 fuse` is the product's way to do this; this example measures the filter alone.)
use std::io::{BufRead, BufWriter, Write};

use fusion::{
    CompassEmulatorConfig, GyroMapping, ImuSample, KalmanConfig, OrientationEstimator,
    ThesisConfig, ThesisFilter, WithCompassEmulation,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err(
            "usage: broad_fuse IMU.csv OUT.csv [--exact] [--no-kalman] [--compass-hz N]".into(),
        );
    }
    let mut config = ThesisConfig::default();
    let mut compass = CompassEmulatorConfig::default();
    let mut i = 3;
    while i < args.len() {
        match args[i].as_str() {
            "--exact" => config.mapping = GyroMapping::ExactZyx,
            "--no-kalman" => config.kalman = None,
            "--ratio" => {
                i += 1;
                config.kalman = Some(KalmanConfig::with_ratio(args[i].parse()?));
            }
            "--compass-hz" => {
                i += 1;
                compass.rate_hz = args[i].parse()?;
            }
            other => return Err(format!("unknown option {other}").into()),
        }
        i += 1;
    }
    let mut est = WithCompassEmulation::new(ThesisFilter::new(config)?, compass);
    let input = std::io::BufReader::new(std::fs::File::open(&args[1])?);
    let mut out = BufWriter::new(std::fs::File::create(&args[2])?);
    writeln!(out, "t,qw,qx,qy,qz")?;
    let mut last_t: Option<f64> = None;
    for line in input.lines().skip(1) {
        let line = line?;
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse().unwrap_or(f64::NAN))
            .collect();
        if v.len() < 10 {
            continue;
        }
        let t = v[0];
        let dt = last_t.map_or(0.0035, |l| t - l) as f32;
        last_t = Some(t);
        let f = |k: usize| [v[k] as f32, v[k + 1] as f32, v[k + 2] as f32];
        let s = ImuSample {
            dt,
            gyro: f(1),
            accel: f(4),
            compass: None,
            mag: Some(f(7)),
        };
        let _ = est.update(&s); // a refused sample keeps the previous estimate
        let q = est.orientation();
        writeln!(out, "{t},{},{},{},{}", q.w, q.i, q.j, q.k)?;
    }
    Ok(())
}
