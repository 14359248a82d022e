# firmware/host_gpio: the host build of the firmware on Linux GPIO (`bodyschema-gpio`,
# docs/GPIO.md). Built when hal/gpiod is (libgpiod found).
if(NOT TARGET bodyschema::host_sim OR NOT TARGET bodyschema::hal_gpiod OR TARGET bodyschema_gpio_firmware)
  if(NOT TARGET bodyschema::hal_gpiod)
    message(STATUS "firmware/host_gpio: bodyschema-gpio not built: libgpiod not found (tools/deps.sh gpio)")
  endif()
  return()
endif()
find_package(CLI11 REQUIRED)
add_executable(bodyschema_gpio_firmware main.cpp)
set_target_properties(bodyschema_gpio_firmware PROPERTIES OUTPUT_NAME bodyschema-gpio)
target_include_directories(bodyschema_gpio_firmware PRIVATE ${PROJECT_SOURCE_DIR}/firmware/host)
target_link_libraries(bodyschema_gpio_firmware PRIVATE bodyschema::app bodyschema::host_sim bodyschema::hal_gpiod
  bodyschema::hal_replay bodyschema::can_protocol CLI11::CLI11)
bodyschema_warnings(bodyschema_gpio_firmware)

# The gpio-sim helpers (they need the simulator, configured before firmware/).
add_subdirectory(${PROJECT_SOURCE_DIR}/hal/gpiod/tools ${CMAKE_BINARY_DIR}/hal/gpiod/tools)
