// Vector table and reset handler for the STM32F446RE (Cortex-M4F).
//
// Reset: enable the FPU (CPACR, before any floating-point instruction), copy .data,
// zero .bss, point VTOR at the table, run static constructors, call main(). There is no
// host to return to: if main returns, or on any fault or unhandled interrupt, the core
// parks in bodyschema_halt() with interrupts off, where a debugger finds it (IPSR says
// which exception).
#include <array>
#include <cstdint>

#include "hal/stm32f4/registers.hpp"

using Handler = void (*)();

// Linker-script symbols (stm32f446re.ld).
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
void bodyschema_reset_init();
[[noreturn]] void bodyschema_halt() noexcept;
void bodyschema_default_handler() noexcept;
}

// Names follow ST's CMSIS convention, so drivers define e.g. ADC_IRQHandler() to take
// an interrupt over. Positions: RM0390 10.1.3, Table 38 (97 interrupts, 0..96).
#define BODYSCHEMA_STM32F446_HANDLERS(X)                                                    \
  X(NMI_Handler) X(HardFault_Handler) X(MemManage_Handler) X(BusFault_Handler)              \
  X(UsageFault_Handler) X(SVC_Handler) X(DebugMon_Handler) X(PendSV_Handler)                \
  X(SysTick_Handler)                                                                        \
  X(WWDG_IRQHandler) X(PVD_IRQHandler) X(TAMP_STAMP_IRQHandler) X(RTC_WKUP_IRQHandler)      \
  X(FLASH_IRQHandler) X(RCC_IRQHandler) X(EXTI0_IRQHandler) X(EXTI1_IRQHandler)             \
  X(EXTI2_IRQHandler) X(EXTI3_IRQHandler) X(EXTI4_IRQHandler) X(DMA1_Stream0_IRQHandler)    \
  X(DMA1_Stream1_IRQHandler) X(DMA1_Stream2_IRQHandler) X(DMA1_Stream3_IRQHandler)          \
  X(DMA1_Stream4_IRQHandler) X(DMA1_Stream5_IRQHandler) X(DMA1_Stream6_IRQHandler)          \
  X(ADC_IRQHandler) X(CAN1_TX_IRQHandler) X(CAN1_RX0_IRQHandler) X(CAN1_RX1_IRQHandler)     \
  X(CAN1_SCE_IRQHandler) X(EXTI9_5_IRQHandler) X(TIM1_BRK_TIM9_IRQHandler)                  \
  X(TIM1_UP_TIM10_IRQHandler) X(TIM1_TRG_COM_TIM11_IRQHandler) X(TIM1_CC_IRQHandler)        \
  X(TIM2_IRQHandler) X(TIM3_IRQHandler) X(TIM4_IRQHandler) X(I2C1_EV_IRQHandler)            \
  X(I2C1_ER_IRQHandler) X(I2C2_EV_IRQHandler) X(I2C2_ER_IRQHandler) X(SPI1_IRQHandler)      \
  X(SPI2_IRQHandler) X(USART1_IRQHandler) X(USART2_IRQHandler) X(USART3_IRQHandler)         \
  X(EXTI15_10_IRQHandler) X(RTC_Alarm_IRQHandler) X(OTG_FS_WKUP_IRQHandler)                 \
  X(TIM8_BRK_TIM12_IRQHandler) X(TIM8_UP_TIM13_IRQHandler) X(TIM8_TRG_COM_TIM14_IRQHandler) \
  X(TIM8_CC_IRQHandler) X(DMA1_Stream7_IRQHandler) X(FMC_IRQHandler) X(SDIO_IRQHandler)     \
  X(TIM5_IRQHandler) X(SPI3_IRQHandler) X(UART4_IRQHandler) X(UART5_IRQHandler)             \
  X(TIM6_DAC_IRQHandler) X(TIM7_IRQHandler) X(DMA2_Stream0_IRQHandler)                      \
  X(DMA2_Stream1_IRQHandler) X(DMA2_Stream2_IRQHandler) X(DMA2_Stream3_IRQHandler)          \
  X(DMA2_Stream4_IRQHandler) X(CAN2_TX_IRQHandler) X(CAN2_RX0_IRQHandler)                   \
  X(CAN2_RX1_IRQHandler) X(CAN2_SCE_IRQHandler) X(OTG_FS_IRQHandler)                        \
  X(DMA2_Stream5_IRQHandler) X(DMA2_Stream6_IRQHandler) X(DMA2_Stream7_IRQHandler)          \
  X(USART6_IRQHandler) X(I2C3_EV_IRQHandler) X(I2C3_ER_IRQHandler)                          \
  X(OTG_HS_EP1_OUT_IRQHandler) X(OTG_HS_EP1_IN_IRQHandler) X(OTG_HS_WKUP_IRQHandler)        \
  X(OTG_HS_IRQHandler) X(DCMI_IRQHandler) X(FPU_IRQHandler) X(SPI4_IRQHandler)              \
  X(SAI1_IRQHandler) X(SAI2_IRQHandler) X(QUADSPI_IRQHandler) X(CEC_IRQHandler)             \
  X(SPDIF_RX_IRQHandler) X(FMPI2C1_EV_IRQHandler) X(FMPI2C1_ER_IRQHandler)

// Every handler is a weak alias of the default one until a driver defines it.
#define BODYSCHEMA_WEAK_HANDLER(name) \
  extern "C" void name() noexcept __attribute__((weak, alias("bodyschema_default_handler")));
BODYSCHEMA_STM32F446_HANDLERS(BODYSCHEMA_WEAK_HANDLER)
#undef BODYSCHEMA_WEAK_HANDLER
#undef BODYSCHEMA_STM32F446_HANDLERS

namespace {

constexpr std::size_t kInterrupts = 97;
constexpr Handler kReserved = bodyschema_default_handler;  // never raised; caught if it is

struct VectorTable {
  const void* initial_stack_pointer;
  std::array<Handler, 15> exceptions;  // exception numbers 1..15
  std::array<Handler, kInterrupts> interrupts;
};

}  // namespace

// constinit: a table built at run time would be garbage when the core reads it.
extern "C" __attribute__((section(".isr_vector"), used)) constinit const VectorTable
    bodyschema_vector_table = {
        __stack_end,
        {Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler, BusFault_Handler,
         UsageFault_Handler, nullptr, nullptr, nullptr, nullptr, SVC_Handler,
         DebugMon_Handler, nullptr, PendSV_Handler, SysTick_Handler},
        {
            WWDG_IRQHandler,                // 0
            PVD_IRQHandler,                 // 1
            TAMP_STAMP_IRQHandler,          // 2
            RTC_WKUP_IRQHandler,            // 3
            FLASH_IRQHandler,               // 4
            RCC_IRQHandler,                 // 5
            EXTI0_IRQHandler,               // 6
            EXTI1_IRQHandler,               // 7
            EXTI2_IRQHandler,               // 8
            EXTI3_IRQHandler,               // 9
            EXTI4_IRQHandler,               // 10
            DMA1_Stream0_IRQHandler,        // 11
            DMA1_Stream1_IRQHandler,        // 12
            DMA1_Stream2_IRQHandler,        // 13
            DMA1_Stream3_IRQHandler,        // 14
            DMA1_Stream4_IRQHandler,        // 15
            DMA1_Stream5_IRQHandler,        // 16
            DMA1_Stream6_IRQHandler,        // 17
            ADC_IRQHandler,                 // 18
            CAN1_TX_IRQHandler,             // 19
            CAN1_RX0_IRQHandler,            // 20
            CAN1_RX1_IRQHandler,            // 21
            CAN1_SCE_IRQHandler,            // 22
            EXTI9_5_IRQHandler,             // 23
            TIM1_BRK_TIM9_IRQHandler,       // 24
            TIM1_UP_TIM10_IRQHandler,       // 25
            TIM1_TRG_COM_TIM11_IRQHandler,  // 26
            TIM1_CC_IRQHandler,             // 27
            TIM2_IRQHandler,                // 28
            TIM3_IRQHandler,                // 29
            TIM4_IRQHandler,                // 30
            I2C1_EV_IRQHandler,             // 31
            I2C1_ER_IRQHandler,             // 32
            I2C2_EV_IRQHandler,             // 33
            I2C2_ER_IRQHandler,             // 34
            SPI1_IRQHandler,                // 35
            SPI2_IRQHandler,                // 36
            USART1_IRQHandler,              // 37
            USART2_IRQHandler,              // 38
            USART3_IRQHandler,              // 39
            EXTI15_10_IRQHandler,           // 40
            RTC_Alarm_IRQHandler,           // 41
            OTG_FS_WKUP_IRQHandler,         // 42
            TIM8_BRK_TIM12_IRQHandler,      // 43
            TIM8_UP_TIM13_IRQHandler,       // 44
            TIM8_TRG_COM_TIM14_IRQHandler,  // 45
            TIM8_CC_IRQHandler,             // 46
            DMA1_Stream7_IRQHandler,        // 47
            FMC_IRQHandler,                 // 48
            SDIO_IRQHandler,                // 49
            TIM5_IRQHandler,                // 50
            SPI3_IRQHandler,                // 51
            UART4_IRQHandler,               // 52
            UART5_IRQHandler,               // 53
            TIM6_DAC_IRQHandler,            // 54
            TIM7_IRQHandler,                // 55
            DMA2_Stream0_IRQHandler,        // 56
            DMA2_Stream1_IRQHandler,        // 57
            DMA2_Stream2_IRQHandler,        // 58
            DMA2_Stream3_IRQHandler,        // 59
            DMA2_Stream4_IRQHandler,        // 60
            kReserved,                      // 61
            kReserved,                      // 62
            CAN2_TX_IRQHandler,             // 63
            CAN2_RX0_IRQHandler,            // 64
            CAN2_RX1_IRQHandler,            // 65
            CAN2_SCE_IRQHandler,            // 66
            OTG_FS_IRQHandler,              // 67
            DMA2_Stream5_IRQHandler,        // 68
            DMA2_Stream6_IRQHandler,        // 69
            DMA2_Stream7_IRQHandler,        // 70
            USART6_IRQHandler,              // 71
            I2C3_EV_IRQHandler,             // 72
            I2C3_ER_IRQHandler,             // 73
            OTG_HS_EP1_OUT_IRQHandler,      // 74
            OTG_HS_EP1_IN_IRQHandler,       // 75
            OTG_HS_WKUP_IRQHandler,         // 76
            OTG_HS_IRQHandler,              // 77
            DCMI_IRQHandler,                // 78
            kReserved,                      // 79
            kReserved,                      // 80
            FPU_IRQHandler,                 // 81
            kReserved,                      // 82
            kReserved,                      // 83
            SPI4_IRQHandler,                // 84
            kReserved,                      // 85
            kReserved,                      // 86
            SAI1_IRQHandler,                // 87
            kReserved,                      // 88
            kReserved,                      // 89
            kReserved,                      // 90
            SAI2_IRQHandler,                // 91
            QUADSPI_IRQHandler,             // 92
            CEC_IRQHandler,                 // 93
            SPDIF_RX_IRQHandler,            // 94
            FMPI2C1_EV_IRQHandler,          // 95
            FMPI2C1_ER_IRQHandler,          // 96
        },
};

// Assembly so that no compiled prologue can touch the FPU before it is enabled.
extern "C" __attribute__((naked, noreturn)) void Reset_Handler() {
  asm volatile(
      // CPACR: CP10 and CP11 full access (PM0214 4.6.1).
      "ldr r0, =0xE000ED88\n\t"
      "ldr r1, [r0]\n\t"
      "orr r1, r1, #(0xF << 20)\n\t"
      "str r1, [r0]\n\t"
      "dsb\n\t"
      "isb\n\t"
      "bl bodyschema_reset_init\n\t"
      "bl main\n\t"
      "b bodyschema_halt\n\t"
      ".ltorg");
}

extern "C" void bodyschema_reset_init() {
  const std::uint32_t* load = __data_load;
  for (std::uint32_t* word = __data_start; word < __data_end; ++word) *word = *load++;
  for (std::uint32_t* word = __bss_start; word < __bss_end; ++word) *word = 0;
  bodyschema::hal::stm32f4::mmio32(bodyschema::hal::stm32f4::core::kVtor) =
      static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&bodyschema_vector_table));
  for (const Handler* init = __preinit_array_start; init < __preinit_array_end; ++init) (*init)();
  for (const Handler* init = __init_array_start; init < __init_array_end; ++init) (*init)();
}

extern "C" void bodyschema_default_handler() noexcept { bodyschema_halt(); }

extern "C" void bodyschema_halt() noexcept {
  asm volatile("cpsid i" ::: "memory");
  for (;;) {
    asm volatile("" ::: "memory");  // a debugger finds the core here
  }
}
