# firmware/mps2_an386: the image for QEMU's mps2-an386 board (Cortex-M4F), run by CTest
# under qemu-system-arm through tools/arm/qemu-run.sh (CMAKE_CROSSCOMPILING_EMULATOR,
# set by toolchain/arm-none-eabi-cortex-m4f.cmake).
#
#   cmake --build <dir> --target bodyschema_fw_mps2_an386
#   tools/arm/qemu-run.sh <dir>/firmware/mps2_an386/bodyschema_fw_mps2_an386.elf --icount

# The board support lives in hal/mps2_an386; add it here unless hal/ already did.
if(NOT TARGET bodyschema::hal_mps2_an386)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../../hal/mps2_an386
                   ${CMAKE_BINARY_DIR}/hal/mps2_an386)
endif()

add_executable(bodyschema_fw_mps2_an386 main.cpp)
set_target_properties(bodyschema_fw_mps2_an386 PROPERTIES SUFFIX .elf)
target_link_libraries(bodyschema_fw_mps2_an386 PRIVATE bodyschema::hal_mps2_an386)
bodyschema_warnings(bodyschema_fw_mps2_an386)
# The image reads its own source from the host to prove semihosting file access.
target_compile_definitions(bodyschema_fw_mps2_an386 PRIVATE
  BODYSCHEMA_FW_PROBE_FILE="${CMAKE_CURRENT_SOURCE_DIR}/main.cpp")
set(_map $<TARGET_FILE_DIR:bodyschema_fw_mps2_an386>/bodyschema_fw_mps2_an386.map)
# --gc-sections comes with the toolchain file (it pairs with -ffunction-sections there).
target_link_options(bodyschema_fw_mps2_an386 PRIVATE -Wl,-Map=${_map})
set_property(TARGET bodyschema_fw_mps2_an386 APPEND PROPERTY ADDITIONAL_CLEAN_FILES ${_map})
add_custom_command(TARGET bodyschema_fw_mps2_an386 POST_BUILD
  COMMAND ${CMAKE_SIZE} $<TARGET_FILE:bodyschema_fw_mps2_an386>
  VERBATIM)

if(CMAKE_CROSSCOMPILING_EMULATOR)
  # The emulator is prepended: "qemu-run.sh <image> <arguments below>". --icount makes
  # the run deterministic; qemu-run.sh exits non-zero unless QEMU's exit status (main's
  # return value) is as expected AND the output has the line given to --expect.
  add_test(NAME firmware.mps2_an386.board
           COMMAND bodyschema_fw_mps2_an386 --icount --timeout 60
                   --expect "^bodyschema mps2-an386: board OK")
  add_test(NAME firmware.mps2_an386.exit_code
           COMMAND bodyschema_fw_mps2_an386 --icount --timeout 60 --expect-exit 7
                   --expect "main returns 7" -- exit 7)
  # 240 is kExitCodeFault (hal/mps2_an386/include/hal/mps2_an386/board.hpp).
  add_test(NAME firmware.mps2_an386.hard_fault
           COMMAND bodyschema_fw_mps2_an386 --icount --timeout 60 --expect-exit 240
                   --expect "^HardFault: pc 0x" -- fault)
  set_tests_properties(firmware.mps2_an386.board firmware.mps2_an386.exit_code
                       firmware.mps2_an386.hard_fault
                       PROPERTIES LABELS target TIMEOUT 90)
else()
  message(STATUS "firmware/mps2_an386: no CMAKE_CROSSCOMPILING_EMULATOR, image tests not registered")
endif()
