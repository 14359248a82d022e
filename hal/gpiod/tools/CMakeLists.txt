# hal/gpiod/tools: guest-side helpers for the gpio-sim tests (docs/GPIO.md):
# bodyschema-gpio-sim-driver (a stream thresholded onto simulated lines) and
# bodyschema-mcp3008-model (an MCP3x08 answering on simulated lines). Their pure logic
# is gpio_sim_logic.hpp (tested in tests/gpio/gpio_tools_test.cpp). They need the
# simulator, so firmware/host_gpio adds this folder (after host_sim/).
if(TARGET bodyschema_gpio_sim_driver OR NOT TARGET bodyschema::host_sim)
  return()
endif()
find_package(CLI11 REQUIRED)
add_executable(bodyschema_gpio_sim_driver gpio_sim_driver.cpp)
set_target_properties(bodyschema_gpio_sim_driver PROPERTIES OUTPUT_NAME bodyschema-gpio-sim-driver)
target_link_libraries(bodyschema_gpio_sim_driver PRIVATE bodyschema::hal_gpiod_core bodyschema::host_sim
  bodyschema::hal_replay CLI11::CLI11)
bodyschema_warnings(bodyschema_gpio_sim_driver)

add_executable(bodyschema_mcp3008_model mcp3008_model.cpp)
set_target_properties(bodyschema_mcp3008_model PROPERTIES OUTPUT_NAME bodyschema-mcp3008-model)
target_link_libraries(bodyschema_mcp3008_model PRIVATE bodyschema::hal_gpiod_core bodyschema::host_sim
  bodyschema::hal_replay CLI11::CLI11)
bodyschema_warnings(bodyschema_mcp3008_model)
