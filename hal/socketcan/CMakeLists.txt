# hal/socketcan: Linux SocketCAN (CAN_RAW) as the HAL's sample source and schema output.
# The system calls go through an ops table (socket_ops.hpp) so unit tests fake them.
add_library(bodyschema_socketcan STATIC
  src/socket_ops.cpp
  src/socketcan_bus.cpp
  src/socketcan_source.cpp
  src/socketcan_schema_sink.cpp
)
add_library(bodyschema::socketcan ALIAS bodyschema_socketcan)
target_include_directories(bodyschema_socketcan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bodyschema_socketcan PUBLIC bodyschema::can_protocol)
bodyschema_warnings(bodyschema_socketcan)
