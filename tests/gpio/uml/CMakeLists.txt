# tests/gpio/uml: the GPIO tests in a real kernel: user-mode Linux built from Debian's
# linux-source-6.1 with the gpio-sim driver (tools/uml/build-kernel.sh, cached outside
# the build tree), booted once for every check (gpio_uml_suite), each check then
# reported as its own test gpio_uml.<check>. Label gpio. Not under the sanitizers:
# their shadow memory does not fit a user-mode Linux process (as for the vcan suite).
if(BODYSCHEMA_SANITIZE OR NOT CMAKE_SYSTEM_NAME STREQUAL "Linux")
  return()
endif()
if(NOT TARGET bodyschema_uml_shim)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tools/vcan ${CMAKE_BINARY_DIR}/tools/vcan)
endif()

# The kernel: built here only when it is not cached yet (minutes, once per machine and
# kernel config; tools/test.sh builds it before the tests).
add_test(NAME gpio_uml_kernel COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/build-kernel.sh)
set_tests_properties(gpio_uml_kernel PROPERTIES LABELS "gpio" FIXTURES_SETUP gpio_uml_kernel
  SKIP_RETURN_CODE 77 TIMEOUT 1800 RUN_SERIAL TRUE)

# Debian's gpiod tools on the simulated chip; then, where the project's GPIO programs
# are built, the backends against it. gpio_suite.sh runs the same set.
set(GPIO_UML_CHECKS gpiomon_edges gpioget_reads_pull gpioset_drives_value)
if(TARGET bodyschema_gpio_firmware)
  list(APPEND GPIO_UML_CHECKS missing_chip busy_line)
endif()

set(GPIO_UML_OUT ${CMAKE_CURRENT_BINARY_DIR}/suite)
# (the old results go first, so a guest that never runs cannot leave stale verdicts)
add_test(NAME gpio_uml_suite
  COMMAND sh -c "rm -rf \"$1\" && exec \"$2\" --shim \"$3\" --timeout 240 -- \"$4\" \"$5\" \"$6\" \"$1\""
          gpio_suite ${GPIO_UML_OUT} ${PROJECT_SOURCE_DIR}/tools/uml/uml-run.sh $<TARGET_FILE:bodyschema_uml_shim>
          ${CMAKE_CURRENT_SOURCE_DIR}/gpio_suite.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(gpio_uml_suite PROPERTIES LABELS "gpio" FIXTURES_REQUIRED gpio_uml_kernel
  FIXTURES_SETUP gpio_uml SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
foreach(check ${GPIO_UML_CHECKS})
  add_test(NAME gpio_uml.${check} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/gpio_result.sh ${GPIO_UML_OUT} ${check})
  set_tests_properties(gpio_uml.${check} PROPERTIES LABELS "gpio" FIXTURES_REQUIRED gpio_uml
    SKIP_RETURN_CODE 77)
endforeach()
