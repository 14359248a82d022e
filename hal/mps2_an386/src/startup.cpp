// Vector table, reset handler and fault handlers for QEMU's mps2-an386 (Cortex-M4F).
// See board.hpp for the start-up sequence and mps2_an386.ld for the symbols used here.
#include <array>
#include <cstdint>

#include "hal/mps2_an386/board.hpp"
#include "hal/semihost/semihosting.hpp"
#include "hal/semihost/text_line.hpp"

using Handler = void (*)();

// Linker-script symbols (mps2_an386.ld).
extern "C" {
extern std::uint32_t __stack_end[];
extern std::uint32_t __data_start[];
extern std::uint32_t __data_end[];
extern const std::uint32_t __data_load[];
extern std::uint32_t __bss_start[];
extern std::uint32_t __bss_end[];
extern const Handler __preinit_array_start[];
extern const Handler __preinit_array_end[];
extern const Handler __init_array_start[];
extern const Handler __init_array_end[];

void Reset_Handler();
void bodyschema_default_handler() noexcept;
void bodyschema_reset_init();
[[noreturn]] void bodyschema_exit_from_main(int code);
[[noreturn]] void bodyschema_fault_report(const std::uint32_t* frame, std::uint32_t exc_return);

// Every exception but reset reports itself and stops, unless the program defines a
// handler of the same name.
#define BODYSCHEMA_WEAK_HANDLER(name) \
  void name() noexcept __attribute__((weak, alias("bodyschema_default_handler")))
BODYSCHEMA_WEAK_HANDLER(NMI_Handler);
BODYSCHEMA_WEAK_HANDLER(HardFault_Handler);
BODYSCHEMA_WEAK_HANDLER(MemManage_Handler);
BODYSCHEMA_WEAK_HANDLER(BusFault_Handler);
BODYSCHEMA_WEAK_HANDLER(UsageFault_Handler);
BODYSCHEMA_WEAK_HANDLER(SVC_Handler);
BODYSCHEMA_WEAK_HANDLER(DebugMon_Handler);
BODYSCHEMA_WEAK_HANDLER(PendSV_Handler);
BODYSCHEMA_WEAK_HANDLER(SysTick_Handler);
BODYSCHEMA_WEAK_HANDLER(TIMER0_IRQHandler);  // IRQ 8, CMSDK APB timer 0 (pc_sampler.cpp)
BODYSCHEMA_WEAK_HANDLER(TIMER1_IRQHandler);  // IRQ 9, CMSDK APB timer 1
#undef BODYSCHEMA_WEAK_HANDLER
}

namespace {

// AN386 has 32 external interrupts (QEMU hw/arm/mps2.c: num-irq = 32): UARTs, timers,
// ethernet. Only the two CMSDK timers have named handlers; the rest go to the default.
constexpr std::size_t kExternalInterrupts = 32;
constexpr std::size_t kTimer0Irq = 8;
constexpr std::size_t kTimer1Irq = 9;

struct VectorTable {
  const void* initial_stack_pointer;
  std::array<Handler, 15> exceptions;  // exception numbers 1..15
  std::array<Handler, kExternalInterrupts> interrupts;
};

constexpr std::array<Handler, kExternalInterrupts> unhandled_interrupts() {
  std::array<Handler, kExternalInterrupts> irqs{};
  irqs.fill(bodyschema_default_handler);
  irqs[kTimer0Irq] = TIMER0_IRQHandler;
  irqs[kTimer1Irq] = TIMER1_IRQHandler;
  return irqs;
}

}  // namespace

// Placed at address 0 by the linker script; the core loads SP and PC from here at reset.
// constinit: a table built at run time would be garbage when the core reads it.
extern "C" __attribute__((section(".isr_vector"), used)) constinit const VectorTable
    bodyschema_vector_table = {
    __stack_end,
    {
        Reset_Handler,       // 1
        NMI_Handler,         // 2
        HardFault_Handler,   // 3
        MemManage_Handler,   // 4
        BusFault_Handler,    // 5
        UsageFault_Handler,  // 6
        nullptr,             // 7-10 reserved
        nullptr,
        nullptr,
        nullptr,
        SVC_Handler,       // 11
        DebugMon_Handler,  // 12
        nullptr,           // 13 reserved
        PendSV_Handler,    // 14
        SysTick_Handler,   // 15
    },
    unhandled_interrupts(),
};

// Written in assembly so that nothing touches the stack or the FPU before the FPU is
// enabled and the stack is painted: a compiled prologue could do either.
extern "C" __attribute__((naked, noreturn)) void Reset_Handler() {
  asm volatile(
      // CPACR: CP10 and CP11 (the FPU) full access (ARMv7-M ARM B3.2.20). Without this
      // the first VFP instruction takes a NOCP UsageFault.
      "ldr r0, =0xE000ED88\n\t"
      "ldr r1, [r0]\n\t"
      "orr r1, r1, #(0xF << 20)\n\t"
      "str r1, [r0]\n\t"
      "dsb\n\t"
      "isb\n\t"
      // Paint [__stack_start, sp) with the high-water pattern (stack_usage.hpp). At
      // reset sp = __stack_end, so that is the whole stack.
      "ldr r0, =__stack_start\n\t"
      "mov r1, sp\n\t"
      "ldr r2, =bodyschema_stack_paint_word\n\t"
      "ldr r2, [r2]\n\t"
      "1:\n\t"
      "cmp r0, r1\n\t"
      "bhs 2f\n\t"
      "str r2, [r0], #4\n\t"
      "b 1b\n\t"
      "2:\n\t"
      "bl bodyschema_reset_init\n\t"
      "bl main\n\t"
      "b bodyschema_exit_from_main\n\t"  // r0 = main's return value
      ".ltorg");
}

extern "C" void bodyschema_reset_init() {
  const std::uint32_t* load = __data_load;
  for (std::uint32_t* word = __data_start; word < __data_end; ++word) *word = *load++;
  for (std::uint32_t* word = __bss_start; word < __bss_end; ++word) *word = 0;
  for (const Handler* init = __preinit_array_start; init < __preinit_array_end; ++init) (*init)();
  for (const Handler* init = __init_array_start; init < __init_array_end; ++init) (*init)();
}

extern "C" void bodyschema_exit_from_main(int code) {
  bodyschema::hal::semihost::exit(code);
}

// HardFault (every fault escalates to it unless MemManage/BusFault/UsageFault are
// enabled) and every exception without a handler: pass the stacked exception frame to
// C++. Bit 2 of EXC_RETURN (lr) says which stack the frame was pushed on.
extern "C" __attribute__((naked)) void bodyschema_default_handler() noexcept {
  asm volatile(
      "tst lr, #4\n\t"
      "ite eq\n\t"
      "mrseq r0, msp\n\t"
      "mrsne r0, psp\n\t"
      "mov r1, lr\n\t"
      "b bodyschema_fault_report");
}

extern "C" void bodyschema_fault_report(const std::uint32_t* frame, std::uint32_t exc_return) {
  namespace board = bodyschema::hal::mps2_an386;
  using bodyschema::hal::semihost::hex;
  using board::mmio32;
  std::uint32_t ipsr;
  asm volatile("mrs %0, ipsr" : "=r"(ipsr));
  const std::uint32_t exception = ipsr & 0x1FFU;

  bodyschema::hal::semihost::TextLine<160> line;
  if (exception == 3) {
    line << "HardFault";
  } else {
    line << "unexpected exception " << exception;
    if (exception >= 16) line << " (IRQ " << (exception - 16) << ")";
  }
  // Frame: r0 r1 r2 r3 r12 lr pc xpsr (ARMv7-M ARM B1.5.6).
  line << ": pc " << hex(frame[6]) << " lr " << hex(frame[5]) << " xpsr " << hex(frame[7])
       << " cfsr " << hex(mmio32(board::scb::kCfsr)) << " hfsr " << hex(mmio32(board::scb::kHfsr))
       << " mmfar " << hex(mmio32(board::scb::kMmfar)) << " bfar " << hex(mmio32(board::scb::kBfar))
       << " exc_return " << hex(exc_return);
  bodyschema::hal::semihost::write_line(line.view());
  bodyschema::hal::semihost::exit(board::kExitCodeFault);
}
