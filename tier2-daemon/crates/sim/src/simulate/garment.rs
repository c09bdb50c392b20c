//! The simulated garment as the daemon's byte source: `sim-garment` runs the firmware on the
//! simulated boards and hands over the bridge's serial reads; here they become the pipeline's
//! [`Chunk`]s, exactly what a serial port's reader thread would produce, and the sensors are
//! placed on the segments the simulated boards are mounted on.

use anyhow::Result;
use fusion::body::Segment;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use sim_bus::truth::Motion;
use sim_bus::Garment;
use sim_garment::stream::{GarmentOptions, GarmentRun, RunError, SimGarment};

use tier2_pipeline::config::{SensorPlacement, SuitConfig};
use tier2_pipeline::source::Chunk;

/// The rotation of a sim-bus matrix as the daemon's quaternion.
pub fn to_quaternion(m: &sim_bus::math::Mat3) -> UnitQuaternion<f32> {
    let r = Matrix3::from_fn(|i, j| m.m[i][j] as f32);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r))
}

/// Sensor placements for a motion: the nine segments for a whole body, else the first limbs.
pub fn placements<M: Motion, const N: usize>(
    g: &Garment<M, N>,
    bodies: usize,
) -> Vec<SensorPlacement> {
    let nine = SuitConfig::default().sensors;
    let single = [Segment::LeftUpperArm, Segment::LeftForearm];
    (0..bodies)
        .map(|i| {
            let segment = if bodies == 9 {
                nine[i].segment
            } else {
                single[i.min(1)]
            };
            let mount = g.board(i).map(|b| b.mount.rotation).unwrap_or_default();
            SensorPlacement {
                id: protocol::SensorId::from_nibble(i as u8),
                segment,
                board_to_segment: to_quaternion(&mount),
            }
        })
        .collect()
}

/// The simulated garment as a byte source (`sim_garment::stream::run`): its bridge's reads as
/// the daemon's serial [`Chunk`]s, in time order, with the garment for truth queries.
pub fn run_garment(
    motion: &dyn Motion,
    seed: u64,
    duration_s: f64,
    options: &GarmentOptions,
    on_chunk: &mut dyn FnMut(&Chunk, &SimGarment) -> Result<()>,
) -> Result<GarmentRun> {
    sim_garment::stream::run(motion, seed, duration_s, options, &mut |read, g| {
        let chunk = Chunk {
            source: 0,
            t_host_ns: read.t_ns,
            bytes: read.bytes,
        };
        on_chunk(&chunk, g)
    })
    .map_err(|e| match e {
        RunError::Consumer(e) => e,
        RunError::Duration(d) => {
            anyhow::anyhow!("--duration must be a positive number of seconds up to a day, got {d}")
        }
        e => anyhow::anyhow!("{e}"),
    })
}
