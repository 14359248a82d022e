# hal/stm32f4/logic: the hardware-free parts of the STM32F4 drivers (DMA half-buffer
# bookkeeping, bxCAN mailbox packing, bit timing, the receive queue). Portable: the
# cross build links it into the drivers, the host tests (tests/target) test it.
add_library(bodyschema_stm32f4_logic STATIC
  src/dma_frame_ring.cpp
  src/bxcan_codec.cpp
)
add_library(bodyschema::stm32f4_logic ALIAS bodyschema_stm32f4_logic)
target_include_directories(bodyschema_stm32f4_logic PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include
  # hal::can::CanFrame only (header-only): the frame type every CAN backend shares.
  ${PROJECT_SOURCE_DIR}/hal/can_protocol/include)
target_link_libraries(bodyschema_stm32f4_logic PUBLIC bodyschema::hal)
target_compile_features(bodyschema_stm32f4_logic PUBLIC cxx_std_20)
target_compile_options(bodyschema_stm32f4_logic PRIVATE ${BODYSCHEMA_DSP_WARNINGS} -fno-exceptions)
