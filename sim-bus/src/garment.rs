//! A whole simulated garment: N boards on a motion script, the shared Tier-2 link, and the
//! deterministic scheduler.
//!
//! ```
//! use sim_bus::{Garment, GarmentConfig, motions::StillPose, SimNode, link::CountingSink};
//! let garment = Garment::new(StillPose::default(), GarmentConfig::<9>::new(42));
//! let node = garment.node(0).unwrap(); // sensor bus, gyro ADC, link bus, delay, clock
//! # let _ = node;
//! let mut idle = || {};
//! let mut nodes: [&mut dyn SimNode; 1] = [&mut idle];
//! garment.run_until(1_000_000_000, &mut nodes, &mut CountingSink::default());
//! ```

use crate::board::{Board, BoardConfig, GyroPairAdc, Scene, TruthSource};
use crate::clock::{SimClock, SimDelay};
use crate::i2c::SensorBus;
use crate::indoor_field::IndoorField;
use crate::link::{LinkBus, LinkConfig, Tier2Link, UartSink};
use crate::truth::{BodyState, MagneticEnvironment, Motion};
use core::cell::Cell;

/// A Tier-1 node the scheduler runs: called once per tick, with its board's clock set to the
/// tick time (or later, if the previous tick overran). Everything the node does — bus
/// transactions, ADC conversions, delays — advances that clock; the tick is over when `tick`
/// returns. Any `FnMut()` closure is a node, so the firmware's `Node` plugs in as
/// `|| { let _ = node.tick(); }` without either crate implementing the other's trait.
pub trait SimNode {
    /// Run one tick.
    fn tick(&mut self);
}

impl<F: FnMut()> SimNode for F {
    fn tick(&mut self) {
        self()
    }
}

/// Configuration of a garment of `N` boards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GarmentConfig<const N: usize> {
    /// Seeds every random thing.
    pub seed: u64,
    /// Tick (packet) rate, Hz: 60 (thesis sec. 4.1: 30 or 60).
    pub tick_hz: f64,
    /// The Tier-2 link.
    pub link: LinkConfig,
    /// The magnetic field.
    pub env: MagneticEnvironment,
    /// Indoor disturbances on top of it (`crate::indoor_field`); `None`: the clean field.
    pub indoor: Option<IndoorField>,
    /// Per board; board `i` defaults to body `i`.
    pub boards: [BoardConfig; N],
}

impl<const N: usize> GarmentConfig<N> {
    /// Defaults, board `i` on body `i`.
    pub fn new(seed: u64) -> GarmentConfig<N> {
        let mut boards = [BoardConfig::on(0); N];
        for (i, b) in boards.iter_mut().enumerate() {
            b.body = i;
        }
        GarmentConfig {
            seed,
            tick_hz: 60.0,
            link: LinkConfig::default(),
            env: MagneticEnvironment::default(),
            indoor: None,
            boards,
        }
    }
    /// Every board with perfect sensors.
    pub fn ideal(mut self) -> Self {
        for b in &mut self.boards {
            b.ideal = true;
        }
        self
    }
}

/// Everything a firmware `Node` for one board needs.
#[derive(Debug, Clone, Copy)]
pub struct NodeHandles<'a> {
    /// Sensor-side I²C (ADXL345 at 0x53, HMC6343 at 0x19).
    pub sensor_bus: SensorBus<'a>,
    /// The gyro ADC.
    pub gyro_adc: GyroPairAdc<'a>,
    /// Tier-2 link I²C (frames go to [`LinkConfig::bridge_address`]).
    pub link_bus: LinkBus<'a>,
    /// A delay on the board's clock.
    pub delay: SimDelay<'a>,
    /// The board's clock.
    pub clock: &'a SimClock,
}

/// What a scheduler run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunStats {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that started late (their board was still busy with the previous one).
    pub overruns: u64,
    /// Tick times skipped because a tick ran over more than one period.
    pub skipped: u64,
}

/// A simulated garment of `N` boards on motion `M`. Statically sized (no heap): a nine-board
/// garment is about 150 KB, most of it the bridge's FIFO and staging buffers.
pub struct Garment<M, const N: usize> {
    scene: Scene<M>,
    boards: [Board; N],
    link: Tier2Link,
    seed: u64,
    now: Cell<u64>,
}

impl<M: Motion, const N: usize> core::fmt::Debug for Garment<M, N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Garment")
            .field("boards", &N)
            .field("seed", &self.seed)
            .field("now_ns", &self.now.get())
            .field("link", &self.link)
            .finish()
    }
}

impl<M: Motion, const N: usize> Garment<M, N> {
    /// Build the garment: draw every board's errors from the seed, mount the boards.
    pub fn new(motion: M, config: GarmentConfig<N>) -> Garment<M, N> {
        let boards = core::array::from_fn(|i| {
            let bc = &config.boards[i];
            let mount = bc.mount.unwrap_or_else(|| motion.default_mount(bc.body));
            Board::new(i, bc, mount, config.seed, config.tick_hz)
        });
        Garment {
            scene: Scene {
                motion,
                env: config.env,
                indoor: config.indoor,
            },
            boards,
            link: Tier2Link::with_seed(config.link, config.seed),
            seed: config.seed,
            now: Cell::new(0),
        }
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// The motion.
    pub fn motion(&self) -> &M {
        &self.scene.motion
    }
    /// The motion and field.
    pub fn scene(&self) -> &Scene<M> {
        &self.scene
    }
    /// Board `i`.
    pub fn board(&self, i: usize) -> Option<&Board> {
        self.boards.get(i)
    }
    /// All boards.
    pub fn boards(&self) -> &[Board; N] {
        &self.boards
    }
    /// The Tier-2 link.
    pub fn link(&self) -> &Tier2Link {
        &self.link
    }
    /// Scheduler time: the start of the latest tick run (or the end of the last run).
    pub fn now_ns(&self) -> u64 {
        self.now.get()
    }

    /// The handles for board `i`'s firmware.
    pub fn node(&self, i: usize) -> Option<NodeHandles<'_>> {
        let board = self.boards.get(i)?;
        Some(NodeHandles {
            sensor_bus: SensorBus {
                board,
                truth: &self.scene,
            },
            gyro_adc: GyroPairAdc {
                board,
                truth: &self.scene,
            },
            link_bus: self.link.master(&board.clock),
            delay: SimDelay::new(&board.clock),
            clock: &board.clock,
        })
    }

    /// Exact state of board `i` at `t_ns` (orientation board → ENU, rates, position …).
    pub fn truth(&self, i: usize, t_ns: u64) -> Option<BodyState> {
        let b = self.boards.get(i)?;
        Some(self.scene.board_state(b.body, &b.mount, t_ns))
    }

    /// Run the nodes until simulated time `t_end_ns`: node `k` is board `k`'s firmware (boards
    /// beyond `nodes.len()` stay silent). Ticks run one at a time in order of tick time (ties by
    /// board index), so a run is a pure function of the seed, the motion and the nodes. Before
    /// each tick, the link is settled up to the earliest pending tick and bridge output goes to
    /// `sink`; at the end it is settled up to `t_end_ns`. Call again to continue.
    ///
    /// A tick that runs past the next tick time makes that tick start late (an overrun); one
    /// that runs past several loses all but the last of them, as a periodic timer interrupt
    /// does (its pending flag is a single bit).
    pub fn run_until(
        &self,
        t_end_ns: u64,
        nodes: &mut [&mut dyn SimNode],
        sink: &mut dyn UartSink,
    ) -> RunStats {
        let n = nodes.len().min(N);
        let mut stats = RunStats::default();
        loop {
            let mut next: Option<(u64, usize)> = None;
            for (i, b) in self.boards[..n].iter().enumerate() {
                let t = b.next_tick.get();
                if next.is_none_or(|(nt, _)| t < nt) {
                    next = Some((t, i));
                }
            }
            let Some((t, i)) = next else { break };
            if t >= t_end_ns {
                break;
            }
            self.link.settle(t, sink);
            self.now.set(t);
            let b = &self.boards[i];
            if b.clock.now_ns() > t {
                b.overruns.set(b.overruns.get() + 1);
                stats.overruns += 1;
            } else {
                b.clock.set_ns(t);
            }
            nodes[i].tick();
            b.ticks.set(b.ticks.get() + 1);
            stats.ticks += 1;
            // A periodic timer's interrupt flag is one bit: if the tick ran past several tick
            // times, one late tick follows at once and the rest are lost.
            let mut nt = t + b.period_ns;
            let now = b.clock.now_ns();
            if now > nt + b.period_ns {
                let missed = (now - nt) / b.period_ns;
                nt += missed * b.period_ns;
                b.skipped.set(b.skipped.get() + missed);
                stats.skipped += missed;
            }
            b.next_tick.set(nt);
        }
        self.link.settle(t_end_ns, sink);
        self.now.set(self.now.get().max(t_end_ns));
        stats
    }
}
