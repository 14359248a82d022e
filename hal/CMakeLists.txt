# hal/: the interfaces (header-only) and one folder per backend. A program picks a
# backend by linking its target.
add_library(bodyschema_hal INTERFACE)
add_library(bodyschema::hal ALIAS bodyschema_hal)
set_target_properties(bodyschema_hal PROPERTIES EXPORT_NAME hal)
target_include_directories(bodyschema_hal INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/bodyschema>)
target_compile_features(bodyschema_hal INTERFACE cxx_std_20)
# The schema a sink publishes is the estimator's output: its plain data types
# (dsp::MorphologyEvent) come from dsp/.
target_link_libraries(bodyschema_hal INTERFACE bodyschema::dsp)

add_subdirectory(can_protocol)
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(semihost)
  add_subdirectory(mps2_an386)
  add_subdirectory(stm32f4)
else()
  add_subdirectory(semihost)  # its recorded-stream parser is hal/replay's too
  add_subdirectory(replay)
  add_subdirectory(candump)
  add_subdirectory(socketcan)
  add_subdirectory(gpiod)
endif()
