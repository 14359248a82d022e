# The other way in: this source tree added to someone else's project with
# add_subdirectory (as a git submodule or FetchContent would), the simulator off, and the
# same consumer program linked against the targets it defines.
cmake_minimum_required(VERSION 3.25)
project(bodyschema_subdirectory LANGUAGES CXX)

set(BODYSCHEMA_HOST_SIM OFF CACHE BOOL "")
add_subdirectory(${BODYSCHEMA_SOURCE_DIR} bodyschema)
if(TARGET smoothed_correlation_test OR TARGET dsp_bench)
  message(FATAL_ERROR "tests or benchmarks were configured below the top level")
endif()

add_executable(sweep_consumer ${CMAKE_CURRENT_SOURCE_DIR}/../consumer/main.cpp)
target_link_libraries(sweep_consumer PRIVATE bodyschema::app bodyschema::metrics)
target_compile_options(sweep_consumer PRIVATE -Wall -Wextra -Werror)
