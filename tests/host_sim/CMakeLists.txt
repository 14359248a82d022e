# tests/host_sim/: one program per host_sim unit.
bodyschema_test(host_sim_geometry_test SOURCES geometry_test.cpp
  LABELS "unit;host_sim" LIBS bodyschema::host_sim)
bodyschema_test(host_sim_light_model_test SOURCES light_model_test.cpp
  LABELS "unit;host_sim" LIBS bodyschema::host_sim)
bodyschema_test(host_sim_random_stream_test SOURCES random_stream_test.cpp
  LABELS "unit;host_sim" LIBS bodyschema::host_sim)
bodyschema_test(host_sim_scenario_test SOURCES scenario_test.cpp
  LABELS "unit;host_sim" LIBS bodyschema::host_sim)
# Reads the shipped files directly, to edit them into malformed variants.
target_compile_definitions(host_sim_scenario_test
  PRIVATE HOST_SIM_SCENARIO_DIR="${BODYSCHEMA_SCENARIO_DIR}")
# Whole scenarios (II runs its 150,000 steps), and the no-heap check of read().
bodyschema_test(host_sim_simulated_source_test
  SOURCES simulated_source_test.cpp ../support/allocation_counter.cpp
  LABELS "integration;host_sim;noheap" LIBS bodyschema::host_sim)
target_link_options(host_sim_simulated_source_test
  PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc)
# Committed golden frames (regenerate with HOST_SIM_UPDATE_GOLDEN=1 after an intended change).
target_compile_definitions(host_sim_simulated_source_test
  PRIVATE HOST_SIM_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")
