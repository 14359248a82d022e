# firmware/host: the host build of the firmware and its command line, `bodyschema`.
if(NOT TARGET bodyschema::host_sim)
  return()
endif()
find_package(CLI11 REQUIRED)
add_executable(bodyschema main.cpp report_sink.cpp truth_csv.cpp)
target_include_directories(bodyschema PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bodyschema PRIVATE bodyschema::app bodyschema::host_sim
  bodyschema::hal_replay bodyschema::metrics CLI11::CLI11)
bodyschema_warnings(bodyschema)
