//! The CMSDK APB UART0 of the MPS2 (ARM DDI 0479C, "APB UART"; QEMU hw/char/cmsdk-apb-uart.c),
//! transmit side only: the bridge's serial output.

use core::ptr::{read_volatile, write_volatile};

/// UART0 base on the AN386 memory map.
const UART0_BASE: usize = 0x4000_4000;
const DATA: usize = 0x000;
const STATE: usize = 0x004;
const CTRL: usize = 0x008;
const BAUDDIV: usize = 0x010;
const STATE_TX_FULL: u32 = 1 << 0;
const CTRL_TX_ENABLE: u32 = 1 << 0;
/// The AN386's 25 MHz peripheral clock over 115200 baud, the bridge's default (SENSORS.md).
const BAUD_DIVISOR: u32 = 25_000_000 / 115_200;

/// UART0, transmitting.
pub struct Uart0 {
    _private: (),
}

impl Uart0 {
    /// Set the divisor and enable the transmitter. Only one `Uart0` is made (in `main`).
    pub fn new() -> Uart0 {
        // SAFETY: UART0's registers are at this fixed address on the AN386 and nothing else in
        // the program touches them.
        unsafe {
            write_volatile((UART0_BASE + BAUDDIV) as *mut u32, BAUD_DIVISOR);
            write_volatile((UART0_BASE + CTRL) as *mut u32, CTRL_TX_ENABLE);
        }
        Uart0 { _private: () }
    }

    /// Send bytes, waiting while the transmit buffer is full.
    pub fn write_all(&mut self, bytes: &[u8]) {
        for &b in bytes {
            // SAFETY: as in `new`; STATE is read-only status, DATA takes one byte.
            unsafe {
                while read_volatile((UART0_BASE + STATE) as *const u32) & STATE_TX_FULL != 0 {}
                write_volatile((UART0_BASE + DATA) as *mut u32, u32::from(b));
            }
        }
    }
}
