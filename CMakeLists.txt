# BodySchema: a robot learns where its light sensors sit from their own signals
# (Sugiura, Matsubara, Katai: TDOA of shadow edges + multidimensional scaling).
#
# Layout (each folder is a layer; a backend is chosen by which target is linked):
#   dsp/       pure, allocation-free estimator core (no OS, no HAL, no I/O)
#   hal/       hardware abstraction: sample sources and schema sinks, one folder per backend
#   host_sim/  the paper's experiments as a simulated sample source
#   firmware/  the application loop and one main per target
#   tests/     GoogleTest unit/property/integration tests and benchmarks
#   toolchain/ cross-compilation toolchain files
cmake_minimum_required(VERSION 3.25)
project(bodyschema VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(BODYSCHEMA_TESTS "Build the host test suite" ${PROJECT_IS_TOP_LEVEL})
option(BODYSCHEMA_BENCHMARKS "Build the Google Benchmark programs" ${PROJECT_IS_TOP_LEVEL})
option(BODYSCHEMA_HOST_SIM "Build the host simulator, its tools and tests" ON)
option(BODYSCHEMA_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(BODYSCHEMA_INSTALL "Generate the install rules (cmake --install) and the CMake package" ${PROJECT_IS_TOP_LEVEL})

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(BodySchemaWarnings)
include(GNUInstallDirs)

if(BODYSCHEMA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Float results must not depend on whether the compiler fuses a*b+c: the host and the
# Cortex-M4 build are compared value for value.
add_compile_options(-ffp-contract=off)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_subdirectory(dsp)
add_subdirectory(hal)

# Before firmware/: cross builds register the QEMU image tests (label "target") there.
if(BODYSCHEMA_TESTS)
  enable_testing()
endif()

if(NOT CMAKE_CROSSCOMPILING AND BODYSCHEMA_HOST_SIM AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/host_sim/CMakeLists.txt)
  add_subdirectory(host_sim)
endif()
add_subdirectory(firmware)
if(BODYSCHEMA_INSTALL)
  include(BodySchemaInstall)
endif()
if(NOT CMAKE_CROSSCOMPILING AND BODYSCHEMA_TESTS)
  add_subdirectory(tests)
elseif(BODYSCHEMA_TESTS)
  add_subdirectory(tests/package)  # the cross build's installed package (label target)
endif()
