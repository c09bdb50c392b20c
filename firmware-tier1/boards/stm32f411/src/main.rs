//! Tier-1 sensor board on an STM32F411CEU6 (WeAct "Black Pill"): wires the board's
//! peripherals into the generic [`firmware_tier1::Node`] and ticks it from a timer.
//!
//! - I2C1 (PB6 SCL, PB7 SDA), 400 kHz: the ADXL345 and the HMC6343, shared through
//!   `embedded-hal-bus` `RefCellDevice`s;
//! - I2C2 (PB10 SCL, PB3 SDA), 400 kHz: the Tier-2 link, this board one of nine masters
//!   writing to the I²C-to-serial bridge (thesis sec. 4.2);
//! - ADC1 on the ten LPR530AL outputs (PA0–PA7, PB0, PB1), 10-bit like the thesis' PIC18 so the
//!   counts need no scaling;
//! - TIM2 paces the ticks (thesis sec. 4.1: a timer sets the 30/60 Hz packet rate), SysTick
//!   serves the drivers' delays and the link backoff, the DWT cycle counter is the node's clock
//!   for its tick budget, and the independent watchdog resets the MCU if a tick ever hangs (the
//!   HAL's I²C waits have no timeout on a bus held low).
//!
//! The board's id comes from `TIER1_SENSOR_ID` at build time (0..=15, default 0). See README.md
//! for the pin map and wiring.
#![no_std]
#![no_main]

use core::cell::RefCell;
use core::convert::Infallible;

use cortex_m_rt::entry;
use embedded_hal_bus::i2c::RefCellDevice;
use firmware_tier1::adc::{GyroAdc, GyroChannel};
use firmware_tier1::time::Clock;
use firmware_tier1::{Node, NodeConfig};
use panic_halt as _;
use protocol::SensorId;
use stm32f4xx_hal::adc::config::{AdcConfig, Resolution, SampleTime};
use stm32f4xx_hal::adc::Adc;
use stm32f4xx_hal::gpio::{Analog, Pin};
use stm32f4xx_hal::i2c::{DutyCycle, I2c, Mode};
use stm32f4xx_hal::pac;
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config;
use stm32f4xx_hal::watchdog::IndependentWatchdog;

/// This board's id on the garment, from `TIER1_SENSOR_ID` (a bad value stops the build).
const SENSOR_ID: u8 = parse_sensor_id(option_env!("TIER1_SENSOR_ID"));

const fn parse_sensor_id(text: Option<&str>) -> u8 {
    let Some(text) = text else { return 0 };
    let bytes = text.as_bytes();
    assert!(!bytes.is_empty(), "TIER1_SENSOR_ID is empty");
    let mut value = 0u32;
    let mut i = 0;
    while i < bytes.len() {
        assert!(
            bytes[i].is_ascii_digit(),
            "TIER1_SENSOR_ID must be a number"
        );
        value = value * 10 + (bytes[i] - b'0') as u32;
        assert!(value < 16, "TIER1_SENSOR_ID must be 0..=15");
        i += 1;
    }
    value as u8
}

/// The ten gyro outputs on ADC1 (RM0383 table 8 / datasheet table 9: PA0–PA7 are IN0–IN7,
/// PB0 and PB1 are IN8 and IN9).
struct GyroPins {
    ax4: Pin<'A', 0, Analog>,
    az4: Pin<'A', 1, Analog>,
    ax1: Pin<'A', 2, Analog>,
    az1: Pin<'A', 3, Analog>,
    avref: Pin<'A', 4, Analog>,
    by4: Pin<'A', 5, Analog>,
    bz4: Pin<'A', 6, Analog>,
    by1: Pin<'A', 7, Analog>,
    bz1: Pin<'B', 0, Analog>,
    bvref: Pin<'B', 1, Analog>,
}

/// ADC1 as the firmware's [`GyroAdc`]: one blocking conversion per call.
struct BoardAdc {
    adc: Adc<pac::ADC1>,
    pins: GyroPins,
}

/// 112 ADC cycles of sampling (5.3 µs at 21 MHz): the LPR530AL outputs drive the 4 pF sample
/// capacitor through their output resistance, and a short sample time would read low.
const SAMPLE: SampleTime = SampleTime::Cycles_112;

impl GyroAdc for BoardAdc {
    type Error = Infallible;

    fn read(&mut self, channel: GyroChannel) -> Result<u16, Infallible> {
        let (adc, p) = (&mut self.adc, &self.pins);
        Ok(match channel {
            GyroChannel::AX4 => adc.convert(&p.ax4, SAMPLE),
            GyroChannel::AZ4 => adc.convert(&p.az4, SAMPLE),
            GyroChannel::AX1 => adc.convert(&p.ax1, SAMPLE),
            GyroChannel::AZ1 => adc.convert(&p.az1, SAMPLE),
            GyroChannel::AVref => adc.convert(&p.avref, SAMPLE),
            GyroChannel::BY4 => adc.convert(&p.by4, SAMPLE),
            GyroChannel::BZ4 => adc.convert(&p.bz4, SAMPLE),
            GyroChannel::BY1 => adc.convert(&p.by1, SAMPLE),
            GyroChannel::BZ1 => adc.convert(&p.bz1, SAMPLE),
            GyroChannel::BVref => adc.convert(&p.bvref, SAMPLE),
        })
    }
}

/// Core clock in MHz (set in `main`).
const SYSCLK_MHZ: u32 = 84;

/// Length of the hard-iron calibration the PB12 strap asks for, ms: the datasheet's two steady
/// 360° turns (one about a horizontal axis, one level) at a comfortable ≈ 30 °/s, with time to
/// start and to change the grip (sim-bus `HardIronTurns` takes 32 s).
const HARD_IRON_CALIBRATION_MS: u32 = 40_000;

/// The DWT cycle counter as the node's microsecond clock. CYCCNT wraps every 51 s at 84 MHz;
/// the node reads it at least once per tick, so accumulating the wrapped differences is exact.
struct CycleClock {
    last: u32,
    cycles: u64,
}

impl CycleClock {
    fn new(mut dcb: cortex_m::peripheral::DCB, mut dwt: cortex_m::peripheral::DWT) -> CycleClock {
        dcb.enable_trace();
        dwt.enable_cycle_counter();
        CycleClock {
            last: cortex_m::peripheral::DWT::cycle_count(),
            cycles: 0,
        }
    }
}

impl Clock for CycleClock {
    fn now_us(&mut self) -> u32 {
        let now = cortex_m::peripheral::DWT::cycle_count();
        self.cycles += u64::from(now.wrapping_sub(self.last));
        self.last = now;
        (self.cycles / u64::from(SYSCLK_MHZ)) as u32
    }
}

#[entry]
fn main() -> ! {
    // Both `take`s succeed exactly once, at reset; there is nothing to fall back to otherwise.
    let (Some(dp), Some(cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        panic!("peripherals taken twice");
    };

    // 25 MHz crystal on the Black Pill; 84 MHz core, APB1 42 MHz (I²C needs ≤ 50 MHz).
    let mut rcc = dp.RCC.freeze(
        Config::hse(25.MHz())
            .sysclk(SYSCLK_MHZ.MHz())
            .pclk1(42.MHz()),
    );

    let mut watchdog = IndependentWatchdog::new(dp.IWDG);
    // Boot includes the HMC6343's 500 ms reset when its rate EEPROM is rewritten.
    watchdog.start(2000.millis());

    let gpioa = dp.GPIOA.split(&mut rcc);
    let gpiob = dp.GPIOB.split(&mut rcc);
    let gpioc = dp.GPIOC.split(&mut rcc);
    let mut led = gpioc.pc13.into_push_pull_output();
    // Calibration strap: PB12 tied to GND at power-up runs the HMC6343's hard-iron user
    // calibration (thesis sec. 3.4.3) for the first HARD_IRON_CALIBRATION_MS; the wearer turns
    // the board steadily twice meanwhile (README). Read once, before anything else starts.
    let strap = gpiob.pb12.into_pull_up_input();
    let hard_iron = strap.is_low();

    let sensors = I2c::new(
        dp.I2C1,
        (gpiob.pb6, gpiob.pb7),
        Mode::fast(400.kHz(), DutyCycle::Ratio2to1),
        &mut rcc,
    );
    let link = I2c::new(
        dp.I2C2,
        // PB3 leaves reset as JTDO (AF0); SWD needs only PA13/PA14, so it can become SDA.
        (gpiob.pb10, gpiob.pb3.into_input()),
        Mode::fast(400.kHz(), DutyCycle::Ratio2to1),
        &mut rcc,
    );
    let sensors = RefCell::new(sensors);

    let adc = Adc::new(
        dp.ADC1,
        true,
        AdcConfig::default().resolution(Resolution::Ten),
        &mut rcc,
    );
    let adc = BoardAdc {
        adc,
        pins: GyroPins {
            ax4: gpioa.pa0.into_analog(),
            az4: gpioa.pa1.into_analog(),
            ax1: gpioa.pa2.into_analog(),
            az1: gpioa.pa3.into_analog(),
            avref: gpioa.pa4.into_analog(),
            by4: gpioa.pa5.into_analog(),
            bz4: gpioa.pa6.into_analog(),
            by1: gpioa.pa7.into_analog(),
            bz1: gpiob.pb0.into_analog(),
            bvref: gpiob.pb1.into_analog(),
        },
    };

    let delay = cp.SYST.delay(&rcc.clocks);
    let clock = CycleClock::new(cp.DCB, cp.DWT);

    let Some(id) = SensorId::new(SENSOR_ID) else {
        unreachable!("parse_sensor_id keeps it below 16");
    };
    let config = NodeConfig {
        hard_iron_calibration_ms: if hard_iron {
            HARD_IRON_CALIBRATION_MS
        } else {
            0
        },
        ..NodeConfig::garment(id)
    };
    let Ok(mut node) = Node::new(
        config,
        RefCellDevice::new(&sensors),
        RefCellDevice::new(&sensors),
        adc,
        link,
        delay,
        clock,
    ) else {
        panic!("garment configuration refused");
    };

    let mut ticker = dp.TIM2.counter_hz(&mut rcc);
    let rate = config.sample_rate.hz() as u32;
    // Cannot fail for 30 or 60 Hz on a 32-bit timer at 84 MHz.
    let _ = ticker.start(rate.Hz());

    node.start();
    watchdog.feed();
    let mut ticks = 0u32;
    loop {
        // `wait` is Ok once per period; an overlong tick finds the flag already set and so
        // catches up instead of drifting.
        let _ = nb::block!(ticker.wait());
        node.tick();
        watchdog.feed();
        ticks = ticks.wrapping_add(1);
        // Heartbeat: the on-board LED (PC13, active low) toggles once a second, five times a
        // second while the compass is in its hard-iron calibration (keep turning).
        let blink = if node.hard_iron_calibrating() {
            (rate / 5).max(1)
        } else {
            rate
        };
        if ticks % blink == 0 {
            led.toggle();
        }
    }
}
