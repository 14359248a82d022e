# Cross toolchain for a Cortex-M4F (ARMv7E-M, single-precision FPv4-SP, hard-float ABI)
# with Debian's gcc-arm-none-eabi + newlib. Used by both boards (hal/mps2_an386 for QEMU,
# hal/stm32f4 for the NUCLEO-F446RE); each board's hal/ target adds its linker script
# and start-up code, so nothing here is board-specific except the test emulator.
#
#   cmake -S . -B build/arm -G Ninja \
#         -DCMAKE_TOOLCHAIN_FILE=toolchain/arm-none-eabi-cortex-m4f.cmake
#
# Needs: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi
#        libstdc++-arm-none-eabi-newlib qemu-system-arm
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

# Bare metal cannot link a test program without a linker script and start-up code,
# so CMake's compiler checks build a static library instead.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# CMake derives ar, ranlib, objcopy and objdump from the compiler's prefix; size it
# does not know about, and the firmware targets print it after linking.
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
find_program(CMAKE_SIZE arm-none-eabi-size REQUIRED)

# -mfloat-abi=hard selects newlib's thumb/v7e-m+fp/hard multilib; every object in an
# image must agree on it. Sections per function/object let --gc-sections drop what
# the firmware does not call (--gc-sections, in the linker flags below).
set(BODYSCHEMA_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
# -fno-math-errno: sqrtf() becomes one VSQRT.F32 instead of a libm call that sets errno
# (which drags in newlib's reentrancy struct and double-precision helpers). Results are
# identical; nothing in the project reads errno after a math call.
# -fstack-usage: every object gets a .su file with each function's frame size, for
# tools/arm/stack_report.sh (the painted high-water mark is the measured total).
set(CMAKE_C_FLAGS_INIT "${BODYSCHEMA_ARM_CPU_FLAGS} -ffunction-sections -fdata-sections -fno-math-errno -fstack-usage")
set(CMAKE_ASM_FLAGS_INIT "${BODYSCHEMA_ARM_CPU_FLAGS}")
# No exceptions, no RTTI (they would pull in the unwinder and its heap use); no guard
# variables for function-local statics (single core, constructed before interrupts are
# enabled); static destructors go through atexit(), which the boards define as a no-op
# because main() never returns to a C library exit().
set(CMAKE_CXX_FLAGS_INIT "${CMAKE_C_FLAGS_INIT} -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
# (The CPU flags reach the link through CMAKE_<LANG>_FLAGS, which CMake also passes
# to the linker driver, so the multilib matches.)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,--gc-sections")

# Search the cross sysroot for libraries and headers only, never the host's; programs
# (code generators, tools) come from the host. Packages may come from the host too:
# Eigen is header-only and architecture-independent, and its package config lives in
# /usr/share/eigen3/cmake.
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# CTest runs cross-built test images through QEMU's mps2-an386 (the only board that can
# run here). The wrapper takes the image as its first argument; see tools/arm/qemu-run.sh.
get_filename_component(_bodyschema_qemu_run "${CMAKE_CURRENT_LIST_DIR}/../tools/arm/qemu-run.sh" ABSOLUTE)
set(CMAKE_CROSSCOMPILING_EMULATOR "${_bodyschema_qemu_run}" CACHE STRING
    "Runs cross-built images: CTest calls <this> <image> <test arguments>")
