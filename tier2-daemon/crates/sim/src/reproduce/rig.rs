//! A thesis rig on the simulated garment, measured the way the real system measures it: the
//! real firmware nodes on the boards (`sim-garment`), their frames through the bridge, the
//! daemon's decoder and trackers — nothing on the way is a stand-in. One run records the
//! bridge's reads; the gyros' zero-rate levels are fitted from the still start (thesis sec.
//! 3.4.4) and the reads are then replayed through a pipeline carrying that calibration.

use anyhow::{Context, Result};
use fusion::calibration::{CalibrationSet, GyroCalibration, SensorCalibration};
use protocol::{AccelCounts, Decoder, Packet, SensorId};
use sim_bus::truth::Motion;
use sim_bus::{Garment, GarmentConfig};

use crate::simulate::{placements, run_garment};
use tier2_pipeline::config::{FilterChoice, SuitConfig};
use tier2_pipeline::source::Chunk;
use tier2_pipeline::tracker::Estimate;
use tier2_pipeline::Pipeline;

/// One data packet as the daemon received it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// Arrival time of the read that completed it, ns of garment time.
    pub t_ns: u64,
    /// The packet.
    pub packet: Packet,
}

/// What the bridge delivered during one run of a rig.
#[derive(Debug, Clone)]
pub struct RigRun {
    /// The bridge's reads, as a serial port returns them.
    pub reads: Vec<Chunk>,
    /// Every packet decoded from them, in order.
    pub packets: Vec<Received>,
    seed: u64,
    bodies: usize,
}

impl RigRun {
    /// Run `motion` (its whole duration after the boards' boot) on the garment of `seed`.
    pub fn record(motion: &dyn Motion, seed: u64) -> Result<RigRun> {
        let mut reads = Vec::new();
        run_garment(
            motion,
            seed,
            motion.duration(),
            &Default::default(),
            &mut |c, _| {
                reads.push(c.clone());
                Ok(())
            },
        )?;
        let mut decoder = Decoder::new();
        let mut packets = Vec::new();
        for r in &reads {
            for packet in decoder.feed(&r.bytes).flatten() {
                packets.push(Received {
                    t_ns: r.t_host_ns,
                    packet,
                });
            }
        }
        Ok(RigRun {
            reads,
            packets,
            seed,
            bodies: motion.body_count().clamp(1, 9),
        })
    }

    /// The accelerometer counts sensor `id` sent, with their arrival times, s.
    pub fn accel(&self, id: u8) -> impl Iterator<Item = (f64, AccelCounts)> + '_ {
        self.data(id).map(|(t, p)| match p {
            Packet::Half(h) => (t, h.accel),
            Packet::Full(f) => (t, f.accel),
            Packet::Announce(_) => unreachable!("data() yields data packets only"),
        })
    }

    /// Data packets of sensor `id` with arrival times, s.
    fn data(&self, id: u8) -> impl Iterator<Item = (f64, &Packet)> + '_ {
        self.packets
            .iter()
            .filter(move |r| r.packet.header().sensor.get() == id)
            .filter(|r| !matches!(r.packet, Packet::Announce(_)))
            .map(|r| (r.t_ns as f64 * 1e-9, &r.packet))
    }

    /// Thesis sec. 3.4.4: sensor `id`'s zero-rate levels from the packets that arrived between
    /// `t0_s` and `t1_s` (the rig holding still).
    pub fn gyro_zero_rate(&self, id: u8, t0_s: f64, t1_s: f64) -> Result<GyroCalibration> {
        let still: Vec<_> = self
            .data(id)
            .filter(|(t, _)| (t0_s..t1_s).contains(t))
            .map(|(_, p)| match p {
                Packet::Half(h) => h.gyro,
                Packet::Full(f) => f.gyro,
                Packet::Announce(_) => unreachable!("data() yields data packets only"),
            })
            .collect();
        GyroCalibration::DATASHEET
            .fit_zero_rate(&still)
            .with_context(|| format!("sensor {id}: no still packets in {t0_s}..{t1_s} s"))
    }

    /// Compass frames of sensor `id`'s full packets.
    pub fn compass_frames(&self, id: u8) -> impl Iterator<Item = protocol::CompassFrame> + '_ {
        self.data(id)
            .filter(|(_, p)| matches!(p, Packet::Full(_)))
            .map(|(_, p)| p.header().compass_frame)
    }

    /// Replay the reads through the daemon's pipeline running `filter`, each of the first
    /// `sensors` boards calibrated with its `gyro` zero rates (datasheet values otherwise), and
    /// return each of those sensors' estimates.
    pub fn estimates(
        &self,
        motion: &dyn Motion,
        filter: FilterChoice,
        gyro: &[GyroCalibration],
    ) -> Result<Vec<Vec<Estimate>>> {
        let probe = Garment::new(motion, GarmentConfig::<9>::new(self.seed));
        let mut config = SuitConfig {
            filter,
            ..SuitConfig::default()
        };
        config.sensors = placements(&probe, self.bodies);
        let mut calibration = CalibrationSet::default();
        for (i, g) in gyro.iter().enumerate() {
            let id = SensorId::from_nibble(i as u8);
            calibration.insert(SensorCalibration {
                gyro: *g,
                ..SensorCalibration::datasheet(id)
            });
        }
        config.calibration = calibration;
        let mut pipeline = Pipeline::new(config, 1);
        let mut out = vec![Vec::new(); gyro.len()];
        for read in &self.reads {
            pipeline.feed(
                read,
                &mut tier2_pipeline::OnEstimate(|e: &tier2_pipeline::tracker::Estimate| {
                    if let Some(v) = out.get_mut(e.sensor.index()) {
                        v.push(*e);
                    }
                }),
            )?;
        }
        pipeline.finish(&mut ())?;
        Ok(out)
    }

    /// The garment of this run, for its exact truth (`Garment::truth`: a function of time
    /// alone, so a fresh garment of the same seed answers for the one that ran).
    pub fn truth<'m>(&self, motion: &'m dyn Motion) -> Garment<&'m dyn Motion, 9> {
        Garment::new(motion, GarmentConfig::<9>::new(self.seed))
    }
}
