# tests/gpio/: the GPIO backends (hal/gpiod) through the fake chip and clock, the MCP3x08
# model, the real libgpiod without a chip, the no-heap test, and the helpers' logic.
# (The in-kernel suite, gpio-sim in user-mode Linux, is tests/gpio/uml/.)
if(NOT TARGET bodyschema::hal_gpiod)
  message(STATUS "tests/gpio: skipped: hal/gpiod is not built (libgpiod not found)")
  return()
endif()

set(GPIO_LABELS "gpio_unit;unit;hal")
bodyschema_test(gpio_config_test SOURCES gpio_config_test.cpp LABELS ${GPIO_LABELS} LIBS bodyschema::hal_gpiod_core)
bodyschema_test(gpio_edge_source_test SOURCES gpio_edge_source_test.cpp LABELS ${GPIO_LABELS}
  LIBS bodyschema::hal_gpiod_core)
bodyschema_test(gpio_spi_adc_source_test SOURCES gpio_spi_adc_source_test.cpp LABELS ${GPIO_LABELS}
  LIBS bodyschema::hal_gpiod_core)
bodyschema_test(gpio_mcp3x08_model_test SOURCES mcp3x08_model_test.cpp LABELS ${GPIO_LABELS}
  LIBS bodyschema::hal_gpiod_core)
bodyschema_test(gpio_libgpiod_chip_port_test SOURCES libgpiod_chip_port_test.cpp LABELS ${GPIO_LABELS}
  LIBS bodyschema::hal_gpiod)
bodyschema_test(gpio_no_heap_test SOURCES no_heap_test.cpp ../support/allocation_counter.cpp
  LABELS "gpio_unit;unit;hal;noheap" LIBS bodyschema::hal_gpiod_core)
target_link_options(gpio_no_heap_test PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gpio_tools_test.cpp)
  bodyschema_test(gpio_tools_test SOURCES gpio_tools_test.cpp LABELS ${GPIO_LABELS} LIBS bodyschema::hal_gpiod_core)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/uml/CMakeLists.txt)
  add_subdirectory(uml)
endif()
