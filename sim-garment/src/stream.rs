//! The simulated garment as a byte source: one real firmware node booted per body of a motion
//! (at most nine), the boards ticking on the shared link, and the bridge's UART output handed
//! on as the reads a serial port would return — bytes closer together than a millisecond arrive
//! as one read, as from a USB-serial adapter. The daemon feeds these reads to the same pipeline
//! as a live port's.

use std::vec::Vec;

use sim_bus::rng::Rng;
use sim_bus::truth::Motion;
use sim_bus::{Garment, GarmentConfig, SimNode};

use crate::node::{after_boot, boot_node, garment_node_config, BootError, BOOT_NS};

/// The nine-board garment on a motion chosen at run time.
pub type SimGarment<'m> = Garment<&'m dyn Motion, 9>;

/// The nine boards' HMC6343 EEPROM images.
pub type CompassEeproms = [[u8; 0x20]; 9];

/// One read from the bridge's serial line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UartRead {
    /// Simulated time the read returned (its last byte's stop bit), ns since power-up.
    pub t_ns: u64,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// Noise on the serial line between the bridge and the daemon (for tests of a damaged link):
/// each byte is flipped in one bit with probability `flip_fraction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineNoise {
    /// Probability per byte, 0..=1.
    pub flip_fraction: f64,
    /// Seed of the noise.
    pub seed: u64,
}

/// How the simulated garment is built and booted, beyond motion, seed and duration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GarmentOptions {
    /// Noise on the serial line.
    pub noise: Option<LineNoise>,
    /// Perfect chips (sim-bus `GarmentConfig::ideal`): an error budget of the filters
    /// themselves.
    pub ideal_sensors: bool,
    /// Each board's HMC6343 EEPROM at power-up (from an earlier run's [`GarmentRun`]); `None`:
    /// factory contents.
    pub compass_eeproms: Option<CompassEeproms>,
    /// The firmware's hard-iron user calibration at boot, ms (`NodeConfig`; 0: none).
    pub hard_iron_calibration_ms: u32,
    /// Indoor magnetic disturbances (sim-bus `indoor_field`); `None`: the clean field.
    pub indoor: Option<sim_bus::indoor_field::IndoorField>,
}

/// What a garment run produced besides its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GarmentRun {
    /// Bytes out of the bridge's UART.
    pub bytes: u64,
    /// Bytes the bridge's FIFO dropped.
    pub bridge_overflow_bytes: u64,
    /// Boards simulated.
    pub boards: usize,
    /// Every board's HMC6343 EEPROM at the end (hard-iron offsets after a calibration), to
    /// power a later run's parts up with, as the real part keeps it.
    pub compass_eeproms: CompassEeproms,
}

/// Why a garment run stopped early.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError<E> {
    /// The duration is not a positive number of seconds up to a day.
    Duration(f64),
    /// A board's firmware refused its configuration.
    Boot {
        /// Board index.
        board: usize,
        /// Why.
        error: BootError,
    },
    /// The consumer of the reads stopped the run.
    Consumer(E),
}

impl<E: core::fmt::Display> core::fmt::Display for RunError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RunError::Duration(d) => write!(
                f,
                "the duration must be a positive number of seconds up to a day, got {d}"
            ),
            RunError::Boot { board, error } => write!(f, "board {board} failed to boot: {error:?}"),
            RunError::Consumer(e) => write!(f, "{e}"),
        }
    }
}

impl<E: core::fmt::Debug + core::fmt::Display> std::error::Error for RunError<E> {}

/// Bytes closer together than this arrive as one read, as from a serial port.
pub const READ_GAP_NS: u64 = 1_000_000;
/// Largest read, bytes.
pub const MAX_READ: usize = 4096;
/// Simulated time per scheduler step.
const STEP_NS: u64 = 50_000_000;
/// Simulated time given to the bridge to drain after the last tick.
const DRAIN_NS: u64 = 100_000_000;

/// Run `duration_s` of `motion` after boot on a garment seeded by `seed`, handing every read of
/// the bridge's serial line to `on_read` in time order, with the garment for truth queries.
pub fn run<E>(
    motion: &dyn Motion,
    seed: u64,
    duration_s: f64,
    options: &GarmentOptions,
    on_read: &mut dyn FnMut(UartRead, &SimGarment) -> Result<(), E>,
) -> Result<GarmentRun, RunError<E>> {
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 24.0 * 3600.0) {
        return Err(RunError::Duration(duration_s));
    }
    let bodies = motion.body_count().clamp(1, 9);
    let mut gc = after_boot(GarmentConfig::<9>::new(seed));
    if options.ideal_sensors {
        gc = gc.ideal();
    }
    gc.indoor = options.indoor;
    for (i, b) in gc.boards.iter_mut().enumerate() {
        b.body = i.min(bodies - 1);
        b.compass_eeprom = options.compass_eeproms.map(|e| e[i]);
    }
    let g = Garment::new(motion, gc);
    let mut nodes = Vec::with_capacity(bodies);
    for board in 0..bodies {
        let mut node_config = garment_node_config(board);
        node_config.hard_iron_calibration_ms = options.hard_iron_calibration_ms;
        let node =
            boot_node(&g, board, node_config).map_err(|error| RunError::Boot { board, error })?;
        nodes.push(node);
    }
    let mut ticking: Vec<_> = nodes
        .iter_mut()
        .map(|n| {
            move || {
                n.tick();
            }
        })
        .collect();
    let mut noise = options.noise.map(|n| (n, Rng::new(n.seed)));
    let end_ns = (duration_s * 1e9) as u64 + BOOT_NS;
    let mut bytes = 0u64;
    let mut t = 0u64;
    // The last step lets the bridge drain what is still queued, with no board ticking.
    while t < end_ns + DRAIN_NS {
        let draining = t >= end_ns;
        t = if draining {
            end_ns + DRAIN_NS
        } else {
            (t + STEP_NS).min(end_ns)
        };
        let mut uart: Vec<(u64, u8)> = Vec::new();
        {
            let mut refs: Vec<&mut dyn SimNode> = if draining {
                Vec::new()
            } else {
                ticking.iter_mut().map(|n| n as &mut dyn SimNode).collect()
            };
            g.run_until(t, &mut refs, &mut |ts: u64, b: u8| uart.push((ts, b)));
        }
        bytes += uart.len() as u64;
        if let Some((n, rng)) = noise.as_mut() {
            for (_, b) in uart.iter_mut() {
                if rng.uniform() < n.flip_fraction {
                    *b ^= 1 << (rng.next_u64() % 8);
                }
            }
        }
        for read in serial_reads(&uart) {
            on_read(read, &g).map_err(RunError::Consumer)?;
        }
    }
    let mut compass_eeproms = [[0u8; 0x20]; 9];
    for (i, e) in compass_eeproms.iter_mut().enumerate() {
        if let Some(b) = g.board(i) {
            *e = *b.compass.borrow().eeprom();
        }
    }
    Ok(GarmentRun {
        bytes,
        bridge_overflow_bytes: g.link().stats().fifo_overflow_bytes,
        boards: bodies,
        compass_eeproms,
    })
}

/// Group timestamped UART bytes into reads: a gap of [`READ_GAP_NS`] or [`MAX_READ`] bytes
/// ends one.
pub fn serial_reads(bytes: &[(u64, u8)]) -> Vec<UartRead> {
    let mut out: Vec<UartRead> = Vec::new();
    let mut last_t = None;
    for &(t, b) in bytes {
        match (out.last_mut(), last_t) {
            (Some(r), Some(lt))
                if t.saturating_sub(lt) < READ_GAP_NS && r.bytes.len() < MAX_READ =>
            {
                r.bytes.push(b);
                r.t_ns = t;
            }
            _ => out.push(UartRead {
                t_ns: t,
                bytes: std::vec![b],
            }),
        }
        last_t = Some(t);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_split_at_gaps_and_size() {
        let bytes: Vec<(u64, u8)> = (0..5000u64)
            .map(|i| (i * 1000, 1u8))
            .chain([(9_000_000_000, 2)])
            .collect();
        let reads = serial_reads(&bytes);
        assert_eq!(reads.len(), 3);
        assert_eq!(reads[0].bytes.len(), MAX_READ);
        assert_eq!(reads[1].bytes.len(), 5000 - MAX_READ);
        assert_eq!(reads[2].bytes, std::vec![2]);
        assert_eq!(reads[2].t_ns, 9_000_000_000);
    }

    #[test]
    fn refuses_a_bad_duration() {
        let motion = sim_bus::motions::StillPose::default();
        for d in [0.0, -1.0, f64::NAN, 1e9] {
            let r = run::<()>(
                &motion,
                1,
                d,
                &GarmentOptions::default(),
                &mut |_, _| Ok(()),
            );
            assert!(matches!(r, Err(RunError::Duration(_))), "{d}: {r:?}");
        }
    }
}
