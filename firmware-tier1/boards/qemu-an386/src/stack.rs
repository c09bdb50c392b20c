//! Stack depth by painting (cortex-m-rt `paint-stack`: at reset every word from `_stack_end`,
//! the end of the statics, to `_stack_start`, the top of RAM, holds 0xCCCC_CCCC). The deepest
//! word that no longer holds the paint is as far as the stack ever grew.

use core::ptr::addr_of;

extern "C" {
    static _stack_start: u32;
    static _stack_end: u32;
    static __sdata: u32;
    static __edata: u32;
    static __sbss: u32;
    static __ebss: u32;
}

/// cortex-m-rt's `STACK_PAINT_VALUE`.
const PAINT: u32 = 0xCCCC_CCCC;

/// Address of the stack's top (its first push goes just below).
pub fn top() -> usize {
    // Only the symbol's address is taken, never its value (no `unsafe` needed for that).
    addr_of!(_stack_start) as usize
}

/// The stack pointer now.
pub fn current() -> usize {
    cortex_m::register::msp::read() as usize
}

/// Lowest address the stack has written since reset.
pub fn deepest() -> usize {
    // SAFETY: [_stack_end, _stack_start) is RAM the linker reserved for the stack; reading it
    // (volatile, word-aligned) is always valid, and nothing else owns the unused part.
    unsafe {
        let mut p = addr_of!(_stack_end);
        let end = top() as *const u32;
        while p < end && core::ptr::read_volatile(p) == PAINT {
            p = p.add(1);
        }
        p as usize
    }
}

/// Bytes of `.data` and `.bss`.
pub fn static_ram() -> usize {
    // Only the symbols' addresses are taken.
    (addr_of!(__edata) as usize - addr_of!(__sdata) as usize)
        + (addr_of!(__ebss) as usize - addr_of!(__sbss) as usize)
}
