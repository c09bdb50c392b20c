//! One simulated Tier-1 board: its clock, device models and mounting, the truth it reads, and
//! its gyro ADC. The sensor bus (`crate::i2c`) and the garment (`crate::garment`) build on it.

use crate::adxl345::{self, Adxl345, Adxl345ErrorSpec, Adxl345Errors};
use crate::clock::{SimClock, NS_PER_S};
use crate::fault::FaultKnobs;
use crate::hmc6343::{Hmc6343, Hmc6343ErrorSpec, Hmc6343Errors, FACTORY_EEPROM};
use crate::indoor_field::IndoorField;
use crate::lpr530al::{
    AdcConfig, GyroChannel, Lpr530, Lpr530ErrorSpec, Lpr530Errors, Lpr530Pair, SimAdcError,
};
use crate::lsm6dsox::{self, Lsm6dsox, Lsm6dsoxErrorSpec, Lsm6dsoxErrors};
use crate::mmc5983ma::{Mmc5983ma, Mmc5983maErrorSpec, Mmc5983maErrors};
use crate::rng::{self, Rng};
use crate::truth::{BoardInputs, BodyState, MagneticEnvironment, Motion, Mount};
use core::cell::{Cell, RefCell};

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
    /// Indoor disturbances on top of it (issue 17), if any.
    pub indoor: Option<IndoorField>,
}

impl<M: Motion> TruthSource for Scene<M> {
    fn board_inputs(&self, body: usize, mount: &Mount, t_ns: u64) -> BoardInputs {
        let state = self.board_state(body, mount, t_ns);
        let mut inputs = BoardInputs::from_state(&state, &self.env);
        if let Some(f) = &self.indoor {
            let t = t_ns as f64 * 1e-9;
            let n = self.motion.body_count();
            let b = f.disturbance_at(state.position, |i| (i < n).then(|| self.motion.body(i, t)));
            inputs.field += state.rotation.tmul_vec(b);
        }
        inputs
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
    /// LSM6DSOX (fitted with [`ChipSet::Lsm6dsoxMmc5983ma`]).
    pub imu: FaultKnobs,
    /// MMC5983MA (fitted with [`ChipSet::Lsm6dsoxMmc5983ma`]).
    pub mag: FaultKnobs,
}

/// Which parts are soldered on the board (issue 29: the thesis' gyros and compass are no longer
/// made). The parts of the other set are not fitted: their addresses are never acknowledged
/// and the gyro ADC reports an error, as [`FaultKnobs::absent`] makes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ChipSet {
    /// ADXL345 at [`BoardConfig::adxl_address`], two LPR530AL on the ADC, HMC6343 at 0x19.
    #[default]
    Thesis,
    /// LSM6DSOX at [`BoardConfig::imu_address`] and MMC5983MA at 0x30, both on the sensor bus
    /// (`docs/hardware.md`).
    Lsm6dsoxMmc5983ma,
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
    /// The parts fitted: [`ChipSet::Thesis`].
    pub chips: ChipSet,
    /// LSM6DSOX address: 0x6A (SDO/SA0 low, the breakout as shipped).
    pub imu_address: u8,
    /// LSM6DSOX error distribution.
    pub imu_spec: Lsm6dsoxErrorSpec,
    /// MMC5983MA error distribution.
    pub mag_spec: Mmc5983maErrorSpec,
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
            chips: ChipSet::Thesis,
            imu_address: lsm6dsox::ADDRESS,
            imu_spec: Lsm6dsoxErrorSpec::default(),
            mag_spec: Mmc5983maErrorSpec::default(),
            ideal: false,
            faults: BoardFaults::default(),
            phase_ns: None,
            clock_ppm: None,
        }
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
    /// The parts fitted.
    pub chips: ChipSet,
    /// LSM6DSOX address.
    pub imu_address: u8,
    /// The LSM6DSOX (absent unless [`ChipSet::Lsm6dsoxMmc5983ma`]).
    pub imu: RefCell<Lsm6dsox>,
    /// The MMC5983MA (absent unless [`ChipSet::Lsm6dsoxMmc5983ma`]).
    pub mag: RefCell<Mmc5983ma>,
    pub(crate) period_ns: u64,
    pub(crate) next_tick: Cell<u64>,
    pub(crate) ticks: Cell<u64>,
    pub(crate) overruns: Cell<u64>,
    pub(crate) skipped: Cell<u64>,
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
    pub(crate) fn new(
        index: usize,
        cfg: &BoardConfig,
        mount: Mount,
        seed: u64,
        tick_hz: f64,
    ) -> Board {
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
        // The current parts draw from their own stream, so adding them left every thesis-part
        // draw (and every figure measured with them) as it was.
        let mut r2 = Rng::new(rng::derive(bseed, 0xE8));
        let (ie, me) = if cfg.ideal {
            (Lsm6dsoxErrors::ideal(), Mmc5983maErrors::ideal())
        } else {
            (
                Lsm6dsoxErrors::draw(&cfg.imu_spec, &mut r2),
                Mmc5983maErrors::draw(&cfg.mag_spec, &mut r2),
            )
        };
        let mut faults = cfg.faults;
        match cfg.chips {
            ChipSet::Thesis => {
                faults.imu.absent = true;
                faults.mag.absent = true;
            }
            ChipSet::Lsm6dsoxMmc5983ma => {
                faults.accel.absent = true;
                faults.gyro_a.absent = true;
                faults.gyro_b.absent = true;
                faults.compass.absent = true;
            }
        }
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
                faults.accel,
                rng::derive(bseed, 1),
            )),
            compass: RefCell::new(Hmc6343::with_eeprom(
                ce,
                faults.compass,
                rng::derive(bseed, 2),
                0,
                cfg.compass_eeprom.unwrap_or(FACTORY_EEPROM),
            )),
            gyros: RefCell::new(Lpr530Pair::new(
                Lpr530::new(ge_a, faults.gyro_a, rng::derive(bseed, 3)),
                Lpr530::new(ge_b, faults.gyro_b, rng::derive(bseed, 4)),
                adc,
                rng::derive(bseed, 5),
            )),
            chips: cfg.chips,
            imu_address: cfg.imu_address,
            imu: RefCell::new(Lsm6dsox::new(
                cfg.imu_address,
                ie,
                faults.imu,
                rng::derive(bseed, 6),
            )),
            mag: RefCell::new(Mmc5983ma::new(me, faults.mag, rng::derive(bseed, 7))),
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

/// The ten-channel gyro ADC of one board: one conversion per [`GyroPairAdc::read`].
#[derive(Clone, Copy)]
pub struct GyroPairAdc<'a> {
    pub(crate) board: &'a Board,
    pub(crate) truth: &'a dyn TruthSource,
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

impl GyroPairAdc<'_> {
    /// Convert one output at the board's current time (advancing it by one conversion).
    pub fn read(&mut self, channel: GyroChannel) -> Result<u16, SimAdcError> {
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
