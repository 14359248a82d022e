/* Linker script for QEMU's mps2-an386 (Arm MPS2 FPGA image AN386, Cortex-M4 + FPU).
 *
 * Memory map, as QEMU models it (hw/arm/mps2.c, shared by AN385/AN386/AN500):
 *   0x00000000 .. 0x003fffff  ZBT SSRAM1, 4 MB   - code; QEMU -kernel loads the ELF here
 *   0x00400000 .. 0x007fffff  mirror of SSRAM1     (not used)
 *   0x01000000 .. 0x01003fff  block RAM, 16 KB     (not used)
 *   0x20000000 .. 0x203fffff  ZBT SSRAM2&3, 4 MB   - data, bss, stack
 *   0x21000000 .. 0x21ffffff  PSRAM, 16 MB         (not used)
 * SSRAM1 is RAM on the board, but it is treated as read-only here so that the image is
 * laid out like a flash image: .data is loaded after the code and copied by the reset
 * handler, exactly as on the STM32F4 (hal/stm32f4/stm32f446re.ld).
 *
 * The stack sits at the bottom of RAM, so overflowing it runs off the start of RAM
 * (0x1fffffff and below, an unimplemented region in QEMU) instead of silently
 * overwriting .data/.bss. Its size is __stack_size (default 64 KB); override with
 * -Wl,--defsym=__stack_size=N. The reset handler paints it, see stack_usage.hpp.
 *
 * There is no heap: no _sbrk, no "end" symbol; the hal target wraps malloc so any use
 * of it fails to link.
 */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)
__stack_size = DEFINED(__stack_size) ? __stack_size : 64K;

SECTIONS
{
  /* The core reads the initial SP and the reset vector from address 0 (VTOR = 0). */
  .isr_vector ORIGIN(CODE) :
  {
    KEEP(*(.isr_vector))
  } > CODE

  .text :
  {
    *(.text .text.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
    KEEP(*(.init))
    KEEP(*(.fini))
  } > CODE

  .rodata :
  {
    . = ALIGN(4);
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > CODE

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > CODE

  /* Static constructors, run by the reset handler in this order. */
  .preinit_array :
  {
    . = ALIGN(4);
    __preinit_array_start = .;
    KEEP(*(.preinit_array*))
    __preinit_array_end = .;
  } > CODE
  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array*))
    __init_array_end = .;
  } > CODE
  /* Static destructors never run (main's return ends the program), so these stay
     empty; kept only so that a stray entry is visible in the map file. */
  .fini_array :
  {
    . = ALIGN(4);
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array*))
  } > CODE

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_start = .;
    . += __stack_size;
    . = ALIGN(8);
    __stack_end = .;        /* initial SP: AAPCS wants it 8-byte aligned */
  } > RAM

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > CODE
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  /* Debug sections are kept by the default placement rules. */
}
