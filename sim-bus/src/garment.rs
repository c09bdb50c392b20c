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

use crate::adxl345::{self, Adxl345, Adxl345ErrorSpec, Adxl345Errors};
use crate::clock::{SimClock, SimDelay, NS_PER_S};
use crate::fault::FaultKnobs;
use crate::hmc6343::{Hmc6343, Hmc6343ErrorSpec, Hmc6343Errors, FACTORY_EEPROM};
use crate::i2c::SensorBus;
use crate::link::{LinkBus, LinkConfig, Tier2Link, UartSink};
use crate::lpr530al::{
    AdcConfig, GyroAdc, GyroChannel, Lpr530, Lpr530ErrorSpec, Lpr530Errors, Lpr530Pair, SimAdcError,
};
use crate::rng::{self, Rng};
use crate::truth::{BoardInputs, BodyState, MagneticEnvironment, Motion, Mount};
use core::cell::{Cell, RefCell};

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

/// Truth for boards: the motion plus the magnetic environment (object-safe, so handles need no
/// generic parameters).
pub trait TruthSource {
    /// The inputs of a board mounted by `mount` on `body`, at `t_ns`.
    fn board_inputs(&self, body: usize, mount: &Mount, t_ns: u64) -> BoardInputs;
    /// The board's exact state (orientation, rates, position …) at `t_ns`.
    fn board_state(&self, body: usize, mount: &Mount, t_ns: u64) -> BodyState;
}

/// A motion in a magnetic environment.
#[derive(Debug, Clone)]
pub struct Scene<M> {
    /// The motion.
    pub motion: M,
    /// The field.
    pub env: MagneticEnvironment,
}

impl<M: Motion> TruthSource for Scene<M> {
    fn board_inputs(&self, body: usize, mount: &Mount, t_ns: u64) -> BoardInputs {
        BoardInputs::from_state(&self.board_state(body, mount, t_ns), &self.env)
    }
    fn board_state(&self, body: usize, mount: &Mount, t_ns: u64) -> BodyState {
        mount.board_state(&self.motion.body(body, t_ns as f64 * 1e-9))
    }
}

/// Fault knobs of one board's devices.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoardFaults {
    /// ADXL345.
    pub accel: FaultKnobs,
    /// LPR530AL chip A.
    pub gyro_a: FaultKnobs,
    /// LPR530AL chip B.
    pub gyro_b: FaultKnobs,
    /// HMC6343.
    pub compass: FaultKnobs,
}

/// One board's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardConfig {
    /// Motion body the board is on (garment: the [`crate::skeleton::Segment`] index).
    pub body: usize,
    /// Mount; `None` uses the motion's [`Motion::default_mount`].
    pub mount: Option<Mount>,
    /// Sensor-side I²C clock, Hz: 400 000 (both parts support fast mode).
    pub sensor_bus_hz: u32,
    /// ADXL345 address: 0x53 (ALT ADDRESS low).
    pub adxl_address: u8,
    /// ADXL345 error distribution.
    pub accel_spec: Adxl345ErrorSpec,
    /// LPR530AL error distribution (both chips).
    pub gyro_spec: Lpr530ErrorSpec,
    /// HMC6343 error distribution.
    pub compass_spec: Hmc6343ErrorSpec,
    /// The HMC6343's stored EEPROM at power-up, as [`Hmc6343::eeprom`] returns it — e.g. taken
    /// at the end of an earlier run with the same seed after a user calibration (the offsets
    /// belong to that seed's drawn unit), since the real part keeps its EEPROM across power
    /// cycles. `None`: [`FACTORY_EEPROM`]. Taken as is (see [`crate::hmc6343`]).
    pub compass_eeprom: Option<[u8; 0x20]>,
    /// ADC.
    pub adc: AdcConfig,
    /// Perfect sensors (errors `ideal()`), for tests that need exact readings.
    pub ideal: bool,
    /// Faults.
    pub faults: BoardFaults,
    /// First tick time, ns; `None`: drawn uniformly over one period from the seed.
    pub phase_ns: Option<u64>,
    /// The board oscillator's frequency error, ppm; `None`: drawn N(0, 30 ppm) from the seed
    /// (a typical crystal tolerance). It makes masters' phases drift through each other, which
    /// is what makes real collisions.
    pub clock_ppm: Option<f64>,
}

impl BoardConfig {
    /// Defaults for a board on `body`.
    pub fn on(body: usize) -> BoardConfig {
        BoardConfig {
            body,
            mount: None,
            sensor_bus_hz: 400_000,
            adxl_address: adxl345::ADDRESS,
            accel_spec: Adxl345ErrorSpec::default(),
            gyro_spec: Lpr530ErrorSpec::default(),
            compass_spec: Hmc6343ErrorSpec::default(),
            compass_eeprom: None,
            adc: AdcConfig::default(),
            ideal: false,
            faults: BoardFaults::default(),
            phase_ns: None,
            clock_ppm: None,
        }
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

/// One simulated Tier-1 board: its clock and device models.
pub struct Board {
    index: usize,
    /// The board's clock.
    pub clock: SimClock,
    /// Motion body.
    pub body: usize,
    /// Mount on the body.
    pub mount: Mount,
    /// Sensor bus clock, Hz.
    pub sensor_bus_hz: u32,
    /// ADXL345 address.
    pub adxl_address: u8,
    /// The accelerometer.
    pub adxl: RefCell<Adxl345>,
    /// The compass.
    pub compass: RefCell<Hmc6343>,
    /// The gyros and ADC.
    pub gyros: RefCell<Lpr530Pair>,
    period_ns: u64,
    next_tick: Cell<u64>,
    ticks: Cell<u64>,
    overruns: Cell<u64>,
    skipped: Cell<u64>,
    cache: Cell<Option<(u64, BoardInputs)>>,
}

impl core::fmt::Debug for Board {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Board")
            .field("index", &self.index)
            .field("body", &self.body)
            .field("now_ns", &self.clock.now_ns())
            .finish()
    }
}

impl Board {
    fn new(index: usize, cfg: &BoardConfig, mount: Mount, seed: u64, tick_hz: f64) -> Board {
        let bseed = rng::derive(seed, 0x100 + index as u64);
        let mut r = Rng::new(rng::derive(bseed, 0xE7));
        let (ae, ge_a, ge_b, ce) = if cfg.ideal {
            (
                Adxl345Errors::ideal(),
                Lpr530Errors::ideal(),
                Lpr530Errors::ideal(),
                Hmc6343Errors::ideal(),
            )
        } else {
            (
                Adxl345Errors::draw(&cfg.accel_spec, &mut r),
                Lpr530Errors::draw(&cfg.gyro_spec, &mut r),
                Lpr530Errors::draw(&cfg.gyro_spec, &mut r),
                Hmc6343Errors::draw(&cfg.compass_spec, &mut r),
            )
        };
        let nominal = NS_PER_S as f64 / tick_hz.max(1e-3);
        let ppm = cfg.clock_ppm.unwrap_or_else(|| r.normal() * 30.0);
        let period_ns = libm::round(nominal * (1.0 + ppm * 1e-6)).max(1.0) as u64;
        let phase = cfg
            .phase_ns
            .unwrap_or_else(|| (r.uniform() * nominal) as u64);
        let noisy = if cfg.ideal { 0.0 } else { 1.0 };
        let mut adc = cfg.adc;
        adc.noise_lsb_rms *= noisy;
        Board {
            index,
            clock: SimClock::new(),
            body: cfg.body,
            mount,
            sensor_bus_hz: cfg.sensor_bus_hz,
            adxl_address: cfg.adxl_address,
            adxl: RefCell::new(Adxl345::new(
                cfg.adxl_address,
                ae,
                cfg.faults.accel,
                rng::derive(bseed, 1),
            )),
            compass: RefCell::new(Hmc6343::with_eeprom(
                ce,
                cfg.faults.compass,
                rng::derive(bseed, 2),
                0,
                cfg.compass_eeprom.unwrap_or(FACTORY_EEPROM),
            )),
            gyros: RefCell::new(Lpr530Pair::new(
                Lpr530::new(ge_a, cfg.faults.gyro_a, rng::derive(bseed, 3)),
                Lpr530::new(ge_b, cfg.faults.gyro_b, rng::derive(bseed, 4)),
                adc,
                rng::derive(bseed, 5),
            )),
            period_ns,
            next_tick: Cell::new(phase),
            ticks: Cell::new(0),
            overruns: Cell::new(0),
            skipped: Cell::new(0),
            cache: Cell::new(None),
        }
    }

    /// The board's index in its garment.
    pub fn index(&self) -> usize {
        self.index
    }
    /// Tick period (with the oscillator error), ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }
    /// Next scheduled tick, ns.
    pub fn next_tick_ns(&self) -> u64 {
        self.next_tick.get()
    }
    /// Ticks run so far.
    pub fn ticks(&self) -> u64 {
        self.ticks.get()
    }
    /// Ticks that started late because the previous one ran past the tick time.
    pub fn overruns(&self) -> u64 {
        self.overruns.get()
    }

    /// Tick times lost because a tick ran over more than one period (see [`Garment::run_until`]).
    pub fn skipped(&self) -> u64 {
        self.skipped.get()
    }

    /// Truth inputs at `t` (memoised for the most recent instant).
    pub fn inputs_at(&self, truth: &dyn TruthSource, t: u64) -> BoardInputs {
        if let Some((ct, v)) = self.cache.get() {
            if ct == t {
                return v;
            }
        }
        let v = truth.board_inputs(self.body, &self.mount, t);
        self.cache.set(Some((t, v)));
        v
    }
}

/// The ten-channel gyro ADC of one board, as the firmware sees it ([`GyroAdc`]).
#[derive(Clone, Copy)]
pub struct GyroPairAdc<'a> {
    board: &'a Board,
    truth: &'a dyn TruthSource,
}

impl core::fmt::Debug for GyroPairAdc<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("GyroPairAdc")
            .field("board", &self.board.index)
            .finish()
    }
}

/// The gyro outputs follow the truth on this grid, ns. The LPR530AL's outputs are band-limited
/// (≤ 140 Hz, SENSORS.md), so they move by well under 1 % of a cycle in 250 µs, while a node's
/// ten back-to-back conversions (12 µs apart) would otherwise each re-evaluate the whole
/// kinematic chain: on the QEMU board, in soft-float f64, that alone kept the paced garment
/// from real time.
pub const GYRO_TRUTH_GRID_NS: u64 = 250_000;

impl GyroAdc for GyroPairAdc<'_> {
    type Error = SimAdcError;
    fn read(&mut self, channel: GyroChannel) -> Result<u16, SimAdcError> {
        let now = self.board.clock.now_ns();
        let inputs = self
            .board
            .inputs_at(self.truth, now - now % GYRO_TRUTH_GRID_NS);
        let conversion = self.board.gyros.borrow().adc.conversion_ns;
        let r = self.board.gyros.borrow_mut().convert(now, channel, &inputs);
        self.board.clock.advance_ns(conversion);
        r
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
