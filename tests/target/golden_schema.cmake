# CTest script (cmake -P): run a firmware image on a recorded stream under QEMU and
# compare the schema text it writes with a committed golden file, byte for byte.
#   -DRUN=<qemu-run.sh> -DIMAGE=<elf> -DSTREAM=<csv> -DEXPECTED=<txt> -DACTUAL=<txt>
foreach(var RUN IMAGE STREAM EXPECTED ACTUAL)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "golden_schema.cmake: -D${var}=... is required")
  endif()
endforeach()
get_filename_component(_dir "${ACTUAL}" DIRECTORY)
file(MAKE_DIRECTORY "${_dir}")
file(REMOVE "${ACTUAL}")
execute_process(
  COMMAND "${RUN}" "${IMAGE}" --icount --timeout 120 -- run --stream "${STREAM}" --dump "${ACTUAL}"
  RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "FAIL: ${IMAGE} exited with ${status}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files "${EXPECTED}" "${ACTUAL}"
                RESULT_VARIABLE differ)
if(differ)
  execute_process(COMMAND diff "${EXPECTED}" "${ACTUAL}" OUTPUT_VARIABLE delta)
  string(SUBSTRING "${delta}" 0 2000 delta)
  message(FATAL_ERROR "FAIL: ${ACTUAL} differs from the golden ${EXPECTED}:\n${delta}\n"
          "If dsp/ changed the numbers on purpose, regenerate the golden files with "
          "tools/arm/compare_host_target.sh --update-golden and review the diff.")
endif()
message(STATUS "PASS: the target's schema equals ${EXPECTED} bit for bit")
