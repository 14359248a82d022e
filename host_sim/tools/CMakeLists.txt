# host_sim/tools: programs built on the simulator. bodyschema-can-node: a virtual CAN
# sensor node (docs/CAN.md).
if(TARGET bodyschema_can_node)
  return()
endif()
find_package(CLI11 REQUIRED)
add_executable(bodyschema_can_node can_node.cpp)
set_target_properties(bodyschema_can_node PROPERTIES OUTPUT_NAME bodyschema-can-node)
target_link_libraries(bodyschema_can_node PRIVATE bodyschema::host_sim bodyschema::socketcan
  bodyschema::candump bodyschema::can_config CLI11::CLI11)
bodyschema_warnings(bodyschema_can_node)
