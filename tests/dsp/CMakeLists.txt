bodyschema_test(lag_covariance_test SOURCES lag_covariance_test.cpp
  LABELS "property;dsp" LIBS bodyschema::dsp bodyschema_reference TIMEOUT 900)
bodyschema_test(lag_kernels_test SOURCES lag_kernels_test.cpp LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(correlation_kernels_test SOURCES correlation_kernels_test.cpp
  LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(cross_correlation_test SOURCES cross_correlation_test.cpp
  LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(power_iteration_mds_test SOURCES power_iteration_mds_test.cpp
  LABELS "property;dsp" LIBS bodyschema::dsp Eigen3::Eigen)
bodyschema_test(stress_refinement_test SOURCES stress_refinement_test.cpp
  LABELS "property;dsp" LIBS bodyschema::dsp Eigen3::Eigen)
bodyschema_test(similarity_distance_test SOURCES similarity_distance_test.cpp LABELS "unit;dsp"
  LIBS bodyschema::dsp)
bodyschema_test(noise_monitor_test SOURCES noise_monitor_test.cpp LABELS "unit;dsp"
  LIBS bodyschema::dsp)
bodyschema_test(clustering_test SOURCES clustering_test.cpp LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(body_schema_estimator_test SOURCES body_schema_estimator_test.cpp
  LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(smoothed_correlation_test SOURCES smoothed_correlation_test.cpp
  LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(smoothed_kernels_test SOURCES smoothed_kernels_test.cpp
  LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(confident_distance_test SOURCES confident_distance_test.cpp
  LABELS "unit;dsp" LIBS bodyschema::dsp)
bodyschema_test(path_completion_test SOURCES path_completion_test.cpp
  LABELS "property;dsp" LIBS bodyschema::dsp)
bodyschema_test(metrics_test SOURCES metrics_test.cpp LABELS "unit;dsp" LIBS bodyschema::metrics)
bodyschema_test(no_heap_test SOURCES no_heap_test.cpp ../support/allocation_counter.cpp
  LABELS "unit;dsp;noheap" LIBS bodyschema::dsp)
target_link_options(no_heap_test PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc)

# A bad compile-time configuration must fail to build (static_assert in the type).
add_executable(static_config_rejected EXCLUDE_FROM_ALL static_config_rejected.cpp)
target_link_libraries(static_config_rejected PRIVATE bodyschema::dsp)
add_test(NAME static_config_rejected
  COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target static_config_rejected)
# Passes only when the build fails for the right reason (the output names it).
set_tests_properties(static_config_rejected PROPERTIES LABELS "unit;dsp"
  PASS_REGULAR_EXPRESSION "invalid EstimatorConfig")
bodyschema_test(zero_lag_distance_test SOURCES zero_lag_distance_test.cpp LABELS "unit;dsp"
  LIBS bodyschema::dsp Eigen3::Eigen)
