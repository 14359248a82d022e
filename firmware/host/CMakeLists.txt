# firmware/host: the host build of the firmware and its command line, `bodyschema`.
if(NOT TARGET bodyschema::host_sim)
  return()
endif()
find_package(CLI11 REQUIRED)

# What the reports need (metrics per publication, snapshots, truth files); the
# integration tests use it too.
add_library(bodyschema_host_report STATIC report_sink.cpp truth_csv.cpp)
add_library(bodyschema::host_report ALIAS bodyschema_host_report)
target_include_directories(bodyschema_host_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bodyschema_host_report PUBLIC bodyschema::hal PRIVATE bodyschema::metrics)
bodyschema_warnings(bodyschema_host_report)

add_executable(bodyschema main.cpp)
target_link_libraries(bodyschema PRIVATE bodyschema::app bodyschema::host_sim
  bodyschema::hal_replay bodyschema::candump bodyschema::host_report CLI11::CLI11)
bodyschema_warnings(bodyschema)
if(BODYSCHEMA_INSTALL)
  # <prefix>/bin/bodyschema; its scenarios go to <prefix>/share/bodyschema/scenarios
  # (host_sim/CMakeLists.txt), where it finds them once the source tree is gone.
  install(TARGETS bodyschema RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
