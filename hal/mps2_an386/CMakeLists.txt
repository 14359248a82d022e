# hal/mps2_an386: board support for QEMU's mps2-an386 (Arm AN386 FPGA image, Cortex-M4F).
# Start-up code, linker script, SysTick timing, stack painting and a sampling profiler;
# console, host files and the exit status go through Arm semihosting (hal/semihost).
# Link bodyschema::hal_mps2_an386 into an executable to get a runnable image; nothing
# else is needed (no crt0, no newlib syscalls, no heap).
#
# It is an OBJECT library so that the vector table and handlers are always linked in
# (a static archive member nobody references would be dropped); --gc-sections removes
# whatever the image does not use.
if(NOT TARGET bodyschema::hal_semihost)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../semihost ${CMAKE_BINARY_DIR}/hal/semihost)
endif()

add_library(bodyschema_hal_mps2_an386 OBJECT
  src/startup.cpp
  src/systick.cpp
  src/stack_usage.cpp
  src/pc_sampler.cpp
  src/libc_stubs.cpp
)
add_library(bodyschema::hal_mps2_an386 ALIAS bodyschema_hal_mps2_an386)
target_include_directories(bodyschema_hal_mps2_an386 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bodyschema_hal_mps2_an386 PUBLIC bodyschema::hal bodyschema::hal_semihost)
target_compile_features(bodyschema_hal_mps2_an386 PUBLIC cxx_std_20)
bodyschema_warnings(bodyschema_hal_mps2_an386)

set(BODYSCHEMA_MPS2_AN386_LINKER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)
target_link_options(bodyschema_hal_mps2_an386 INTERFACE
  -T${BODYSCHEMA_MPS2_AN386_LINKER_SCRIPT}
  # Our own Reset_Handler replaces crt0 (newlib's rdimon crt0 faults on this board).
  -nostartfiles
  --specs=nano.specs
  # No heap: every allocator entry point is wrapped and the wrappers are never defined,
  # so anything that allocates (operator new, std::function, printf's buffers, ...)
  # fails to link with "undefined reference to `__wrap_malloc'" naming the caller.
  # There is no _sbrk either.
  -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
  -Wl,--wrap=_malloc_r,--wrap=_calloc_r,--wrap=_realloc_r,--wrap=_free_r
)
set_property(TARGET bodyschema_hal_mps2_an386 APPEND PROPERTY
  INTERFACE_LINK_DEPENDS ${BODYSCHEMA_MPS2_AN386_LINKER_SCRIPT})
