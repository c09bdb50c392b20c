//! The Tier-1 firmware on QEMU's `mps2-an386` (Cortex-M4F): the garment's nine `Node`s run on
//! `sim-bus` device models driven by the natural full-body motion, share the simulated
//! multi-master Tier-2 link, and the bridge's serial output leaves through the CMSDK UART0.
//!
//! Arguments come through semihosting (see README.md):
//! - none (or `realtime`): ticks paced by SysTick in real time, forever — a live daemon reads
//!   UART0 through `-serial pty`;
//! - `ticks=N`: each node runs exactly N ticks as fast as the emulator goes, then a summary
//!   (link counters, stack depth) is printed on the semihosting console and the firmware exits
//!   through semihosting with status 0;
//! - `seed=S`: the garment's seed (sensor errors, phases, oscillator errors).
//!
//! Like the real board, `main` only wires things together: every node is the library's
//! `Node`, exactly as on the STM32F411, over `sim-bus`'s buses instead of the chip's, wired by `sim-garment`.
#![no_std]
#![no_main]

mod args;
mod stack;
mod uart;

use core::fmt::Write as _;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio};
use sim_bus::motions::FullBodySequence;
use sim_bus::{Garment, GarmentConfig, SimNode};
use sim_garment::{after_boot, boot_node, garment_node_config, FirmwareNode, BOOT_NS};

use args::Args;
use uart::Uart0;

/// The garment's boards (thesis sec. 3.3).
const BOARDS: usize = 9;
const NS_PER_S: u64 = 1_000_000_000;
/// The AN386's core clock (QEMU hw/arm/mps2.c: SYSCLK 25 MHz), for SysTick pacing.
const CORE_HZ: u32 = 25_000_000;

type SimTier1<'a> = FirmwareNode<'a>;

/// Print on the semihosting console (QEMU's stdout), ignoring a host that has none.
fn say(args: core::fmt::Arguments<'_>) {
    if let Ok(mut out) = hio::hstdout() {
        let _ = out.write_fmt(args);
    }
}

/// Stop with a failure status the test harness sees.
fn fail(args: core::fmt::Arguments<'_>) -> ! {
    if let Ok(mut err) = hio::hstderr() {
        let _ = err.write_fmt(args);
        let _ = err.write_str("\n");
    }
    loop {
        debug::exit(debug::EXIT_FAILURE);
    }
}

#[entry]
fn main() -> ! {
    let mut line = [0u8; 256];
    let args = match Args::parse(args::cmdline(&mut line)) {
        Ok(a) => a,
        Err(e) => fail(format_args!("bad arguments: {e:?}")),
    };
    let mut uart = Uart0::new();

    // Boards tick from `BOOT_NS` on, each with a seeded power-on skew (sim_garment).
    let config = after_boot(GarmentConfig::<BOARDS>::new(args.seed));
    let tick_hz = config.tick_hz as u32;
    let period_ns = NS_PER_S / u64::from(tick_hz);
    let garment = Garment::new(FullBodySequence::default(), config);

    // Boot all boards at t = 0 of their clocks, together, as at power-on (device init and the
    // boot announce); the bytes reach the UART once the scheduler settles the link.
    let mut nodes: [SimTier1<'_>; BOARDS] =
        core::array::from_fn(|i| match boot_node(&garment, i, garment_node_config(i)) {
            Ok(n) => n,
            Err(e) => fail(format_args!("board {i}: {e:?}")),
        });

    let stack_at_loop = stack::current();
    let limit = args.ticks.unwrap_or(u32::MAX);
    let mut ticked = [0u32; BOARDS];
    {
        let mut ticking = nodes.each_mut().zip_ticks(&mut ticked, limit);
        let mut refs: [&mut dyn SimNode; BOARDS] =
            ticking.each_mut().map(|n| n as &mut dyn SimNode);
        let mut sink = |_t_ns: u64, byte: u8| uart.write_all(&[byte]);
        match args.ticks {
            Some(n) => {
                // One period more than N covers every board's skew and oscillator error.
                let end = BOOT_NS + (u64::from(n) + 1) * period_ns + NS_PER_S / 10;
                garment.run_until(end, &mut refs, &mut sink);
                // Let the bridge's FIFO drain through the UART.
                garment.run_until(end + NS_PER_S, &mut [], &mut sink);
            }
            None => {
                // Real time: SysTick wraps once per tick period of emulated (host) time.
                let Some(mut cp) = cortex_m::Peripherals::take() else {
                    fail(format_args!("core peripherals taken twice"))
                };
                cp.SYST.set_clock_source(SystClkSource::Core);
                cp.SYST.set_reload(CORE_HZ / tick_hz - 1);
                cp.SYST.clear_current();
                cp.SYST.enable_counter();
                let mut t = BOOT_NS;
                loop {
                    while !cp.SYST.has_wrapped() {}
                    t += period_ns;
                    garment.run_until(t, &mut refs, &mut sink);
                }
            }
        }
    }

    let link = garment.link().stats();
    say(format_args!(
        "tier1-qemu-an386 seed={} ticks={} nodes={}\n",
        args.seed, limit, BOARDS
    ));
    for (i, node) in nodes.iter().enumerate() {
        let s = node.stats();
        say(format_args!(
            "node {i}: ticks={} delivered={} announces={} retries={} dropped={} faults={} max_tick_us={}\n",
            ticked[i],
            s.delivered,
            s.announces,
            s.retries,
            s.dropped_out_of_time + s.dropped_link_error,
            s.device_faults,
            s.max_busy_us
        ));
    }
    say(format_args!(
        "link: frames={} bytes={} arbitration_losses={} waits={} fifo_overflow={} fifo_high_water={} uart_bytes={}\n",
        link.frames,
        link.bytes_received,
        link.arbitration_losses,
        link.waits,
        link.fifo_overflow_bytes,
        link.fifo_high_water,
        link.uart_bytes
    ));
    let used = stack::deepest();
    say(format_args!(
        "stack: total_used={} below_loop={} static_ram={}\n",
        stack::top() - used,
        stack_at_loop.saturating_sub(used),
        stack::static_ram()
    ));
    loop {
        debug::exit(debug::EXIT_SUCCESS);
    }
}

/// Wrap each node in a [`SimNode`] that runs at most `limit` ticks and counts them.
trait ZipTicks<'n, 'g> {
    fn zip_ticks(self, counts: &'n mut [u32; BOARDS], limit: u32) -> [LimitedNode<'n, 'g>; BOARDS];
}

impl<'n, 'g> ZipTicks<'n, 'g> for [&'n mut SimTier1<'g>; BOARDS] {
    fn zip_ticks(self, counts: &'n mut [u32; BOARDS], limit: u32) -> [LimitedNode<'n, 'g>; BOARDS] {
        let mut counts = counts.each_mut().into_iter();
        self.map(|node| LimitedNode {
            node,
            // Both arrays have BOARDS entries, so this never runs out.
            count: counts
                .next()
                .unwrap_or_else(|| fail(format_args!("tick counters"))),
            limit,
        })
    }
}

/// A node that stops after `limit` ticks (the fixed-tick mode: every board sends exactly N).
struct LimitedNode<'n, 'g> {
    node: &'n mut SimTier1<'g>,
    count: &'n mut u32,
    limit: u32,
}

impl SimNode for LimitedNode<'_, '_> {
    fn tick(&mut self) {
        if *self.count < self.limit {
            self.node.tick();
            *self.count += 1;
        }
    }
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    fail(format_args!("HardFault at pc={:#010x}", frame.pc()))
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    fail(format_args!("panic: {info}"))
}
