/* STM32F411CEU6: 512 KiB flash, 128 KiB SRAM (RM0383 sec. 3, 2.3). The firmware is held to
   the thesis' PIC18 class (<= 32 KiB flash, <= 4 KiB static RAM, checked by `xtask size`);
   the linker gets the real part so the stack can use the rest of RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
