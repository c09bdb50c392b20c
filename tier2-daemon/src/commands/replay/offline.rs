//! `tier2 replay --offline`: every sensor's samples smoothed over the whole recording
//! ([`fusion::quaternion::smooth`]: forward, backward, forward, the two directions averaged)
//! instead of filtered as they came — the reprocessing of a take after the fact.
//!
//! Two passes over the same chunks. The first runs the pipeline with estimators that keep each
//! sensor's calibrated samples exactly as its tracker makes them (and whether the online filter
//! refused each); then each sensor's samples are smoothed. The second runs the pipeline again,
//! each sensor's estimator handing out its smoothed orientation sample by sample, so decoding,
//! sample times, packets, body frames and the recording are the online replay's, and only the
//! orientations (and what is derived from them) are the smoother's.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use anyhow::{bail, Result};
use fusion::{ImuSample, OrientationEstimator, QuaternionFilter, SampleError};
use nalgebra::UnitQuaternion;

use tier2_outlets::Fanout;
use tier2_pipeline::config::{FilterChoice, SuitConfig};
use tier2_pipeline::source::Chunk;
use tier2_pipeline::Pipeline;

/// One sensor's samples from the first pass and the online filter's verdict on each.
#[derive(Default)]
struct Take {
    samples: Vec<ImuSample>,
    refused: Vec<Option<SampleError>>,
}

type Takes = BTreeMap<u8, Arc<Mutex<Take>>>;

/// First pass: the online filter, keeping every sample it is given.
struct Collect {
    filter: QuaternionFilter,
    take: Arc<Mutex<Take>>,
}

impl OrientationEstimator for Collect {
    fn update(&mut self, sample: &ImuSample) -> Result<(), SampleError> {
        let r = self.filter.update(sample);
        // A poisoned lock only means another tracker panicked; the data is still ours.
        let mut take = self.take.lock().unwrap_or_else(|e| e.into_inner());
        take.samples.push(*sample);
        take.refused.push(r.err());
        r
    }
    fn orientation(&self) -> UnitQuaternion<f32> {
        self.filter.orientation()
    }
    fn reset(&mut self) {
        self.filter.reset();
    }
    fn name(&self) -> &'static str {
        "quaternion"
    }
}

/// Second pass: the smoothed orientations, one per sample, in the first pass' order.
struct Playback {
    smoothed: Vec<UnitQuaternion<f32>>,
    refused: Vec<Option<SampleError>>,
    next: usize,
    current: UnitQuaternion<f32>,
}

impl OrientationEstimator for Playback {
    fn update(&mut self, _sample: &ImuSample) -> Result<(), SampleError> {
        // The same samples come in the same order as in the first pass.
        let i = self.next.min(self.smoothed.len().saturating_sub(1));
        self.next += 1;
        if let Some(q) = self.smoothed.get(i) {
            self.current = *q;
        }
        match self.refused.get(i) {
            Some(Some(e)) => Err(*e),
            _ => Ok(()),
        }
    }
    fn orientation(&self) -> UnitQuaternion<f32> {
        self.current
    }
    /// Playback cannot forget: it keeps its place.
    fn reset(&mut self) {}
    fn name(&self) -> &'static str {
        "quaternion-offline"
    }
}

/// Run `chunks` through the pipeline twice as described above, recording the second pass into
/// `recorder`; the finished pipeline is returned (its counters are the second pass').
pub fn replay_offline(
    config: SuitConfig,
    sources: usize,
    chunks: &[Chunk],
    out: &mut Fanout,
) -> Result<Pipeline> {
    if !matches!(config.filter, FilterChoice::Quaternion(_)) {
        bail!("--offline needs the quaternion filter (the thesis filter has no smoother)");
    }
    let takes: Mutex<Takes> = Mutex::new(BTreeMap::new());
    let mut first = Pipeline::with_estimators(config.clone(), sources, &mut |p, cal| {
        let c = config.filter.quaternion_config_for(cal).unwrap_or_default();
        let take = Arc::new(Mutex::new(Take::default()));
        takes
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(p.id.get(), take.clone());
        Box::new(Collect {
            filter: QuaternionFilter::new(c).unwrap_or_default(),
            take,
        })
    });
    for chunk in chunks {
        first.feed(chunk, &mut ())?;
    }
    drop(first);
    let takes = takes.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut playbacks: BTreeMap<u8, Playback> = BTreeMap::new();
    for (&id, take) in &takes {
        let take = std::mem::take(&mut *take.lock().unwrap_or_else(|e| e.into_inner()));
        let placement = config.sensors.iter().find(|p| p.id.get() == id);
        let cal = placement.map(|p| config.calibration.get_or_datasheet(p.id));
        let c = cal
            .and_then(|cal| config.filter.quaternion_config_for(&cal))
            .unwrap_or_default();
        let mut filter = QuaternionFilter::new(c).unwrap_or_default();
        let mut smoothed = vec![UnitQuaternion::identity(); take.samples.len()];
        fusion::quaternion::smooth(&mut filter, &take.samples, &mut smoothed);
        playbacks.insert(
            id,
            Playback {
                smoothed,
                refused: take.refused,
                next: 0,
                current: UnitQuaternion::identity(),
            },
        );
    }
    let mut second = Pipeline::with_estimators(config, sources, &mut |p, _| {
        Box::new(playbacks.remove(&p.id.get()).unwrap_or(Playback {
            smoothed: Vec::new(),
            refused: Vec::new(),
            next: 0,
            current: UnitQuaternion::identity(),
        }))
    });
    for chunk in chunks {
        second.feed(chunk, out)?;
    }
    Ok(second)
}
