/* Linker script for the STM32F446RE (NUCLEO-F446RE): 512 KB flash, 128 KB SRAM.
 *
 *   0x08000000 .. 0x0807ffff  main flash, 512 KB (RM0390 2.2.2 Table 1, 3.3 Table 4);
 *                             booting from flash (BOOT0 = 0) aliases it at 0x00000000
 *   0x20000000 .. 0x2001bfff  SRAM1, 112 KB
 *   0x2001c000 .. 0x2001ffff  SRAM2, 16 KB (contiguous with SRAM1, used as one region)
 *
 * Same layout as hal/mps2_an386/mps2_an386.ld: vector table first in flash, .data loaded
 * after the code and copied at reset, the stack at the bottom of SRAM so that an
 * overflow leaves SRAM instead of overwriting .data/.bss. __stack_size defaults to
 * 8 KB; override with -Wl,--defsym=__stack_size=N. No heap.
 */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

ENTRY(Reset_Handler)
__stack_size = DEFINED(__stack_size) ? __stack_size : 8K;

SECTIONS
{
  .isr_vector ORIGIN(FLASH) :
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text :
  {
    *(.text .text.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
    KEEP(*(.init))
    KEEP(*(.fini))
  } > FLASH

  .rodata :
  {
    . = ALIGN(4);
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  .preinit_array :
  {
    . = ALIGN(4);
    __preinit_array_start = .;
    KEEP(*(.preinit_array*))
    __preinit_array_end = .;
  } > FLASH
  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array*))
    __init_array_end = .;
  } > FLASH
  .fini_array :
  {
    . = ALIGN(4);
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array*))
  } > FLASH

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_start = .;
    . += __stack_size;
    . = ALIGN(8);
    __stack_end = .;
  } > RAM

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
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
}
