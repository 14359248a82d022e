# firmware/host_can: the host build of the firmware on CAN (`bodyschema-can`).
if(NOT TARGET bodyschema::host_sim OR TARGET bodyschema_can_firmware)
  return()
endif()
find_package(CLI11 REQUIRED)
add_executable(bodyschema_can_firmware main.cpp)
set_target_properties(bodyschema_can_firmware PROPERTIES OUTPUT_NAME bodyschema-can)
target_include_directories(bodyschema_can_firmware PRIVATE ${PROJECT_SOURCE_DIR}/firmware/host)
target_link_libraries(bodyschema_can_firmware PRIVATE bodyschema::app bodyschema::host_sim
  bodyschema::socketcan bodyschema::candump bodyschema::can_config CLI11::CLI11)
bodyschema_warnings(bodyschema_can_firmware)
