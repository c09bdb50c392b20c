//! The real `firmware-tier1` node on a simulated board: the one place that wires the firmware's
//! `Node` to a board's simulated buses, ADC, delay and clock. Firmware tests, the QEMU board,
//! the daemon's `simulate` and the end-to-end tests all build their garments here.

use firmware_tier1::time::Clock;
use firmware_tier1::{Node, NodeConfig};
use protocol::SensorId;

use sim_bus::clock::{SimClock, SimDelay};
use sim_bus::i2c::SensorBus;
use sim_bus::link::LinkBus;
use sim_bus::truth::Motion;
use sim_bus::{Garment, GarmentConfig};

use crate::adc::BoardAdc;

/// A board's simulated clock as the firmware's [`Clock`].
#[derive(Debug, Clone, Copy)]
pub struct BoardTime<'a>(pub &'a SimClock);

impl Clock for BoardTime<'_> {
    fn now_us(&mut self) -> u32 {
        // The firmware's clock wraps at u32 µs (71 minutes) and only takes differences.
        (self.0.now_ns() / 1_000) as u32
    }
}

/// The firmware node of one simulated board (accelerometer and compass share the sensor bus).
pub type FirmwareNode<'a> =
    Node<SensorBus<'a>, SensorBus<'a>, BoardAdc<'a>, LinkBus<'a>, SimDelay<'a>, BoardTime<'a>>;

/// When the boards' tick timers start: a factory HMC6343 needs its rate EEPROM rewritten and a
/// 500 ms reset at boot (`firmware_tier1::hmc6343::Hmc6343::init`), so ticks begin after this.
pub const BOOT_NS: u64 = 600_000_000;

/// `config` with every board's first tick after [`BOOT_NS`], skewed within one period by a
/// seeded amount per board (boards power up together but their timers are not in phase).
pub fn after_boot<const N: usize>(mut config: GarmentConfig<N>) -> GarmentConfig<N> {
    let period = (1e9 / config.tick_hz) as u64;
    for (i, b) in config.boards.iter_mut().enumerate() {
        let skew = sim_bus::rng::derive(config.seed, 0xB007 + i as u64) % period.max(1);
        b.phase_ns = Some(BOOT_NS + skew);
    }
    config
}

/// Why a board's firmware could not be brought up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BootError {
    /// No board with that index.
    NoBoard(usize),
    /// The node refused its configuration.
    Config(firmware_tier1::node::ConfigError),
}

/// Build board `i`'s node with `config` (its sensor id and rates), pointed at the garment's
/// bridge, and boot it (device init, announce) at the board's current time.
pub fn boot_node<M: Motion, const N: usize>(
    garment: &Garment<M, N>,
    i: usize,
    mut config: NodeConfig,
) -> Result<FirmwareNode<'_>, BootError> {
    let h = garment.node(i).ok_or(BootError::NoBoard(i))?;
    config.bridge_address = garment.link().config().bridge_address;
    let mut node = Node::new(
        config,
        h.sensor_bus,
        h.sensor_bus,
        BoardAdc(h.gyro_adc),
        h.link_bus,
        h.delay,
        BoardTime(h.clock),
    )
    .map_err(BootError::Config)?;
    node.start();
    Ok(node)
}

/// The thesis garment's node settings for board `i` (sensor id `i`, 60 Hz, compass every 6th
/// packet, announce every 10 s).
pub fn garment_node_config(i: usize) -> NodeConfig {
    NodeConfig::garment(SensorId::from_nibble(i as u8))
}
