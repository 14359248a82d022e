# host_sim/: the paper's experiments as a simulated SampleSource (host only).
#
# The scenario files are looked up by name in an installed program's
# <DATADIR>/bodyschema/scenarios (found from its own bin/ on Linux), else in
# BODYSCHEMA_SCENARIO_DIR, compiled into the library (the source tree's copy). At run
# time the environment variable of the same name overrides both.
find_package(tomlplusplus 3 REQUIRED)

set(BODYSCHEMA_SCENARIO_DIR "${CMAKE_CURRENT_SOURCE_DIR}/scenarios"
    CACHE PATH "Directory where load_scenario() finds scenarios by name")

add_library(bodyschema_host_sim
  src/geometry.cpp
  src/khepera_fleet.cpp
  src/quadruped.cpp
  src/random_stream.cpp
  src/scenario.cpp
  src/simulated_source.cpp
)
add_library(bodyschema::host_sim ALIAS bodyschema_host_sim)
target_include_directories(bodyschema_host_sim
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bodyschema_host_sim
  PUBLIC bodyschema::hal bodyschema::dsp Eigen3::Eigen
  PRIVATE tomlplusplus::tomlplusplus)
target_compile_features(bodyschema_host_sim PUBLIC cxx_std_20)
include(GNUInstallDirs)
# Where an installed program finds the installed scenarios, relative to its own bin/.
file(RELATIVE_PATH bodyschema_scenarios_from_bin ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/bodyschema/scenarios)
target_compile_definitions(bodyschema_host_sim
  PRIVATE BODYSCHEMA_SCENARIO_DIR="${BODYSCHEMA_SCENARIO_DIR}"
          BODYSCHEMA_INSTALLED_SCENARIOS="${bodyschema_scenarios_from_bin}")
bodyschema_warnings(bodyschema_host_sim)

if(BODYSCHEMA_INSTALL)
  install(DIRECTORY scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/bodyschema/scenarios
          FILES_MATCHING PATTERN "*.toml")
endif()

# Programs built on the simulator: bodyschema-can-node, a virtual CAN sensor node.
add_subdirectory(tools)
