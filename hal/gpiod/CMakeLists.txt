# hal/gpiod: light sensors on Linux GPIO through libgpiod 1.6 (docs/GPIO.md):
# comparator modules as timestamped edges (GpioEdgeSource) and an MCP3008/MCP3208
# bit-banged over four lines (GpioSpiAdcSource). Everything goes through the
# GpioChipPort seam; src/libgpiod_chip_port.cpp is the only file that includes gpiod.h.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBGPIOD IMPORTED_TARGET libgpiod>=1.6)
endif()
if(NOT LIBGPIOD_FOUND)
  message(STATUS "hal/gpiod: not built: libgpiod >= 1.6 not found by pkg-config (tools/deps.sh gpio installs "
                 "libgpiod-dev); bodyschema-gpio and the gpio tests are left out")
  return()
endif()
find_package(tomlplusplus 3 REQUIRED)

# The backend logic and the config, independent of libgpiod (tests link only this).
add_library(bodyschema_hal_gpiod_core STATIC
  src/gpio_config.cpp
  src/gpio_errors.cpp
  src/gpio_edge_source.cpp
  src/gpio_spi_adc_source.cpp
  src/monotonic_clock.cpp
)
add_library(bodyschema::hal_gpiod_core ALIAS bodyschema_hal_gpiod_core)
target_include_directories(bodyschema_hal_gpiod_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bodyschema_hal_gpiod_core PUBLIC bodyschema::hal PRIVATE tomlplusplus::tomlplusplus)
bodyschema_warnings(bodyschema_hal_gpiod_core)

# The real chip: the one file against libgpiod.
add_library(bodyschema_hal_gpiod STATIC src/libgpiod_chip_port.cpp)
add_library(bodyschema::hal_gpiod ALIAS bodyschema_hal_gpiod)
target_link_libraries(bodyschema_hal_gpiod PUBLIC bodyschema::hal_gpiod_core PRIVATE PkgConfig::LIBGPIOD)
bodyschema_warnings(bodyschema_hal_gpiod)
