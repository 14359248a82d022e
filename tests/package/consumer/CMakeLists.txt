# A program of someone else's that uses an installed BodySchema: only find_package and
# the exported targets, nothing from the source tree. tests/package/CMakeLists.txt
# installs the build into a scratch prefix and builds and runs this against it.
cmake_minimum_required(VERSION 3.25)
project(bodyschema_consumer LANGUAGES CXX)

find_package(bodyschema 0.1 CONFIG REQUIRED)

add_executable(sweep_consumer main.cpp)
target_link_libraries(sweep_consumer PRIVATE bodyschema::app bodyschema::metrics)
target_compile_options(sweep_consumer PRIVATE -Wall -Wextra -Werror)
