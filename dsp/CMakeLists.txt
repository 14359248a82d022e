# dsp/: the pure estimator core. No OS, HAL or I/O headers; no heap, exceptions or RTTI.
# The same sources build for the host and for the Cortex-M4.
add_library(bodyschema_dsp STATIC
  src/status.cpp
  src/sample_history.cpp
  src/lag_kernels.cpp
  src/correlation_kernels.cpp
  src/window_kernels.cpp
  src/lag_covariance.cpp
  src/cross_correlation.cpp
  src/incremental_map.cpp
  src/smoothed_correlation.cpp
  src/smoothed_kernels.cpp
  src/null_similarity.cpp
  src/path_completion.cpp
  src/confident_distance.cpp
  src/power_iteration_mds.cpp
  src/stress_refinement.cpp
  src/similarity_distance.cpp
  src/zero_lag_distance.cpp
  src/noise_monitor.cpp
  src/clustering.cpp
  src/body_schema_estimator.cpp
)
add_library(bodyschema::dsp ALIAS bodyschema_dsp)
set_target_properties(bodyschema_dsp PROPERTIES EXPORT_NAME dsp)
target_include_directories(bodyschema_dsp PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/bodyschema>)
target_compile_features(bodyschema_dsp PUBLIC cxx_std_20)
target_compile_options(bodyschema_dsp PRIVATE ${BODYSCHEMA_DSP_WARNINGS} ${BODYSCHEMA_DSP_FLAGS}
  # The hot loops are written to vectorise; -O2 alone uses only the very-cheap model.
  $<$<NOT:$<CONFIG:Debug>>:-O3>)

# Error metrics (eq. 11 and Procrustes): pure and allocation-free too, but only tools
# and tests need them, so the firmware image does not link them.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/metrics.cpp)
  add_library(bodyschema_metrics STATIC src/metrics.cpp)
  add_library(bodyschema::metrics ALIAS bodyschema_metrics)
  set_target_properties(bodyschema_metrics PROPERTIES EXPORT_NAME metrics)
  target_include_directories(bodyschema_metrics PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                       $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/bodyschema>)
  # Eigen is header-only and metrics.hpp does not include it: the installed package
  # needs no Eigen.
  target_link_libraries(bodyschema_metrics PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen>)
  target_compile_definitions(bodyschema_metrics PRIVATE EIGEN_NO_MALLOC)
  target_compile_options(bodyschema_metrics PRIVATE ${BODYSCHEMA_DSP_WARNINGS} ${BODYSCHEMA_DSP_FLAGS})
endif()

# ZeroLagDistance reads the smoothed curves, which only the large mps2-an386 image can
# hold (`--method robust`; the I-a, I-b and STM32F4 images cannot): on targets it is
# built for size.
if(CMAKE_CROSSCOMPILING)
  set_source_files_properties(src/zero_lag_distance.cpp PROPERTIES COMPILE_OPTIONS "-Os")
endif()
