//! `tier2 bench`: measured throughput on this machine of the decoder, each filter and the whole
//! pipeline (bytes → MCAP), the latency from a frame's last byte to its pose leaving the tracker,
//! VMC bundles on loopback, and resident memory over ten simulated minutes. Medians of repeated runs; `--json` prints one
//! object whose keys name each measurement.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::{Context, Result};
use fusion::ImuSample;

use tier2_outlets::Fanout;
use tier2_pipeline::config::{FilterKind, SuitConfig};
use tier2_pipeline::source::Chunk;
use tier2_pipeline::{Event, Pipeline, Sink, SinkError};
use tier2_recording::writer::Recorder;
use tier2_sim::simulate::{run_garment, MotionChoice};

/// One bench run's figures, by name.
pub type Figures = BTreeMap<String, f64>;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Resident set size of this process, MiB (Linux `/proc/self/status`).
pub fn rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The recorded nine-sensor stream the benches replay: `seconds` of natural motion.
pub fn recorded_stream(seconds: f64) -> Result<Vec<Chunk>> {
    let motion = MotionChoice::Natural.motion().context("natural motion")?;
    let mut reads = Vec::new();
    run_garment(&*motion, 11, seconds, &Default::default(), &mut |c, _| {
        reads.push(c.clone());
        Ok(())
    })?;
    Ok(reads)
}

/// Run every measurement; `repeats` runs of each, median reported.
pub fn bench(repeats: usize, progress: &mut dyn FnMut(&str)) -> Result<Figures> {
    let repeats = repeats.max(1);
    let mut f = Figures::new();
    let dir = std::env::temp_dir().join(format!("tier2-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;

    progress("simulating the recorded stream");
    let stream = recorded_stream(60.0)?;
    let bytes: Vec<u8> = stream
        .iter()
        .flat_map(|c| c.bytes.iter().copied())
        .collect();
    let packets = {
        let mut d = protocol::Decoder::new();
        d.feed(&bytes).filter(|r| r.is_ok()).count()
    };

    progress("decoder");
    let mut mbps = Vec::new();
    let mut fps = Vec::new();
    for _ in 0..repeats {
        let start = Instant::now();
        let mut n = 0usize;
        for _ in 0..20 {
            let mut d = protocol::Decoder::new();
            for chunk in bytes.chunks(4096) {
                n += d.feed(chunk).filter(|r| r.is_ok()).count();
            }
        }
        let s = start.elapsed().as_secs_f64();
        mbps.push(20.0 * bytes.len() as f64 / s / 1e6);
        fps.push(n as f64 / s);
    }
    f.insert("decoder_mb_per_s".into(), median(mbps));
    f.insert("decoder_frames_per_s".into(), median(fps));

    // Filters: calibrated samples of sensor 1 (a limb) from the stream, fed in a loop.
    let samples = samples_of(&bytes, 1);
    for kind in &FilterKind::ALL {
        let name = kind.name();
        progress(&format!("filter {name}"));
        let choice = kind.with_defaults();
        let mut rates = Vec::new();
        for _ in 0..repeats {
            let mut est = choice.build();
            let start = Instant::now();
            let mut n = 0usize;
            while start.elapsed().as_secs_f64() < 0.5 {
                for s in &samples {
                    let _ = est.update(s);
                }
                n += samples.len();
            }
            std::hint::black_box(est.orientation());
            rates.push(n as f64 / start.elapsed().as_secs_f64());
        }
        f.insert(format!("filter_{name}_samples_per_s"), median(rates));
    }

    progress("pipeline, bytes to MCAP");
    let mut pps = Vec::new();
    for r in 0..repeats {
        let out = dir.join(format!("bench-{r}.mcap"));
        let mut p = Pipeline::new(SuitConfig::default(), 1);
        let mut rec = Fanout::recording(Recorder::create(&out)?);
        let start = Instant::now();
        for c in &stream {
            p.feed(c, &mut rec)?;
        }
        p.finish(&mut rec)?;
        rec.finish()?;
        pps.push(packets as f64 / start.elapsed().as_secs_f64());
        let _ = std::fs::remove_file(&out);
    }
    f.insert("pipeline_packets_per_s".into(), median(pps));
    f.insert("pipeline_stream_packets".into(), packets as f64);

    progress("latency, frame to pose");
    let (p50, p99) = latency(&bytes, &dir.join("latency.mcap"))?;
    f.insert("latency_p50_us".into(), p50);
    f.insert("latency_p99_us".into(), p99);

    progress("VMC out on loopback");
    let mut vmc = Vec::new();
    for _ in 0..repeats {
        vmc.push(tier2_outlets::vmc::loopback_figures(5000)?);
    }
    f.insert(
        "vmc_bundles_per_s".into(),
        median(vmc.iter().map(|v| v.0).collect()),
    );
    f.insert(
        "vmc_latency_p50_us".into(),
        median(vmc.iter().map(|v| v.1).collect()),
    );
    f.insert(
        "vmc_latency_p99_us".into(),
        median(vmc.iter().map(|v| v.2).collect()),
    );

    progress("memory over ten simulated minutes");
    let (start, end, max) = memory_over(600.0, &dir.join("memory.mcap"))?;
    f.insert("rss_start_mib".into(), start);
    f.insert("rss_end_mib".into(), end);
    f.insert("rss_max_mib".into(), max);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(f)
}

/// Calibrated samples of one sensor, with dt from its sequence numbers.
fn samples_of(bytes: &[u8], sensor: u8) -> Vec<ImuSample> {
    let cal =
        fusion::calibration::SensorCalibration::datasheet(protocol::SensorId::from_nibble(sensor));
    let mut d = protocol::Decoder::new();
    d.feed(bytes)
        .flatten()
        .filter(|p| p.header().sensor.get() == sensor)
        .filter_map(|p| cal.imu_sample(&p, 1.0 / 60.0).ok())
        .collect()
}

/// Feed the stream frame by frame (each frame's last byte arriving alone), timing each frame
/// from the feed call to its estimate leaving the tracker, recording on.
fn latency(bytes: &[u8], out: &std::path::Path) -> Result<(f64, f64)> {
    /// The recording, and when the first estimate of the frame left its tracker.
    struct Timed {
        rec: Fanout,
        begin: Instant,
        seen: Option<std::time::Duration>,
    }
    impl Sink for Timed {
        fn emit(&mut self, event: Event<'_>) -> std::result::Result<(), SinkError> {
            if matches!(event, Event::Estimate { .. }) {
                self.seen = Some(self.begin.elapsed());
            }
            self.rec.emit(event)
        }
    }
    let mut p = Pipeline::new(SuitConfig::default(), 1);
    let mut timed = Timed {
        rec: Fanout::recording(Recorder::create(out)?),
        begin: Instant::now(),
        seen: None,
    };
    let mut times = Vec::new();
    let mut start = 0;
    let mut t_ns = 0u64;
    for (i, &b) in bytes.iter().enumerate() {
        if b != 0 {
            continue;
        }
        let frame = Chunk {
            source: 0,
            t_host_ns: t_ns,
            bytes: bytes[start..=i].to_vec(),
        };
        start = i + 1;
        t_ns += 1_850_000; // 540 packets/s
        timed.begin = Instant::now();
        timed.seen = None;
        p.feed(&frame, &mut timed)?;
        if let Some(d) = timed.seen {
            times.push(d.as_secs_f64() * 1e6);
        }
    }
    p.finish(&mut timed)?;
    timed.rec.finish()?;
    let _ = std::fs::remove_file(out);
    times.sort_by(|a, b| a.total_cmp(b));
    let pick = |q: f64| times[((times.len() - 1) as f64 * q) as usize];
    Ok((pick(0.5), pick(0.99)))
}

/// RSS at the start, end and maximum while `seconds` of the garment run through the pipeline
/// into a recording (the simulation generating the bytes runs alongside).
fn memory_over(seconds: f64, out: &std::path::Path) -> Result<(f64, f64, f64)> {
    let motion = MotionChoice::Natural.motion().context("natural motion")?;
    let mut p = Pipeline::new(SuitConfig::default(), 1);
    let mut rec = Fanout::recording(Recorder::create(out)?);
    let start = rss_mib().unwrap_or(f64::NAN);
    let mut max = start;
    let mut n = 0u64;
    run_garment(&*motion, 12, seconds, &Default::default(), &mut |c, _| {
        p.feed(c, &mut rec)?;
        n += 1;
        if n % 1000 == 0 {
            max = max.max(rss_mib().unwrap_or(f64::NAN));
        }
        Ok(())
    })?;
    p.finish(&mut rec)?;
    rec.finish()?;
    let end = rss_mib().unwrap_or(f64::NAN);
    let _ = std::fs::remove_file(out);
    Ok((start, end, max.max(end)))
}
