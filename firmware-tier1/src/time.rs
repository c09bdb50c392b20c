//! Time for the node's tick budget. embedded-hal 1.0 has delays but no clock, so the firmware
//! defines the one reading it needs; boards implement it over a free-running counter (the
//! STM32F411's DWT cycle counter, QEMU's SysTick, `sim-bus`'s simulated clock).

/// A free-running microsecond counter.
pub trait Clock {
    /// Microseconds since some fixed instant, wrapping at `u32::MAX` (71 minutes): callers only
    /// take differences, with `wrapping_sub`, over far shorter spans.
    fn now_us(&mut self) -> u32;
}

impl<C: Clock + ?Sized> Clock for &mut C {
    fn now_us(&mut self) -> u32 {
        (**self).now_us()
    }
}
