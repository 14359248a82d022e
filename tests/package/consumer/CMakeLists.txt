# A program of someone else's that uses an installed BodySchema: only find_package and
# the exported targets, nothing from the source tree. tests/package/CMakeLists.txt
# installs the build into a scratch prefix and builds and runs this against it.
cmake_minimum_required(VERSION 3.25)
project(bodyschema_consumer LANGUAGES CXX)

# Another minor version is not this one, older or newer (0.x: SameMinorVersion).
foreach(other 0.2 0.0)
  find_package(bodyschema ${other} CONFIG QUIET)
  if(bodyschema_FOUND)
    message(FATAL_ERROR "find_package(bodyschema ${other}) accepted version ${bodyschema_VERSION}")
  endif()
endforeach()
find_package(bodyschema 0.1 CONFIG REQUIRED COMPONENTS dsp hal app metrics)

add_executable(sweep_consumer main.cpp)
target_link_libraries(sweep_consumer PRIVATE bodyschema::app bodyschema::metrics)
target_compile_options(sweep_consumer PRIVATE -Wall -Wextra -Werror)
if(CMAKE_CROSSCOMPILING)
  # A bare-metal link with newlib's stub system calls: the test builds the image, it
  # does not run it (a board's startup and linker script are the firmware's own).
  target_link_options(sweep_consumer PRIVATE --specs=nosys.specs)
endif()

# HEADER_UNIT_DIR (the package test): one source per installed header, each including
# only that header, compiled against the installed targets; HEADER_UNIT_COUNT of them.
if(HEADER_UNIT_DIR)
  file(GLOB header_units ${HEADER_UNIT_DIR}/*.cpp)
  list(LENGTH header_units units)
  if(NOT units EQUAL HEADER_UNIT_COUNT)
    message(FATAL_ERROR "${units} header units in ${HEADER_UNIT_DIR}, expected ${HEADER_UNIT_COUNT}")
  endif()
  add_library(installed_headers OBJECT ${header_units})
  target_link_libraries(installed_headers PRIVATE bodyschema::app bodyschema::metrics)
  target_compile_options(installed_headers PRIVATE -Wall -Wextra -Werror)
  add_dependencies(sweep_consumer installed_headers)
endif()
