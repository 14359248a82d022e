# hal/can_protocol: the BodySchema CAN protocol (docs/CAN.md). The codec is
# freestanding (no heap, exceptions, RTTI or OS headers) and builds for the MCU too; the
# map-file loader and DBC writer are host only.
add_library(bodyschema_can_protocol STATIC
  src/can_map.cpp
  src/sample_codec.cpp
  src/sample_assembler.cpp
  src/schema_codec.cpp
)
add_library(bodyschema::can_protocol ALIAS bodyschema_can_protocol)
target_include_directories(bodyschema_can_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bodyschema_can_protocol PUBLIC bodyschema::hal)
target_compile_options(bodyschema_can_protocol PRIVATE ${BODYSCHEMA_DSP_WARNINGS} ${BODYSCHEMA_DSP_FLAGS})

if(NOT CMAKE_CROSSCOMPILING)
  find_package(tomlplusplus 3 REQUIRED)
  add_library(bodyschema_can_config STATIC src/can_map_file.cpp)
  add_library(bodyschema::can_config ALIAS bodyschema_can_config)
  target_link_libraries(bodyschema_can_config PUBLIC bodyschema::can_protocol
    PRIVATE tomlplusplus::tomlplusplus)
  bodyschema_warnings(bodyschema_can_config)
endif()
