# hal/candump: `candump -l` logs (host only). The line parser/formatter is
# freestanding and fuzzed; the rest reads and writes files.
add_library(bodyschema_candump STATIC
  src/candump_line.cpp
  src/candump_log.cpp
  src/candump_replay_source.cpp
  src/candump_recording_source.cpp
  src/candump_schema_sink.cpp
)
add_library(bodyschema::candump ALIAS bodyschema_candump)
target_include_directories(bodyschema_candump PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bodyschema_candump PUBLIC bodyschema::can_protocol bodyschema::can_config)
bodyschema_warnings(bodyschema_candump)
