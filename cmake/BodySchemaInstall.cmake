# cmake --install: the libraries a program of its own links, their headers, and a CMake
# package, so that another project can
#
#   find_package(bodyschema 0.1 CONFIG REQUIRED)
#   target_link_libraries(my_robot PRIVATE bodyschema::dsp)   # or ::app, ::hal, ::metrics
#
# bodyschema::dsp   the estimator core (dsp/include/dsp/*.hpp)
# bodyschema::metrics  error metrics, eq. 11 and Procrustes
# bodyschema::hal   the sample-source and schema-sink interfaces (header-only)
# bodyschema::app   the firmware main loop (firmware::Application) and the schema text
#
# Components: find_package(bodyschema COMPONENTS dsp app) checks that those are there.
# A cross build installs the same for its target (cmake --install build/arm-cortex-m4f
# --prefix ..., a prefix of its own). The backends (SocketCAN, libgpiod, the boards), the simulator and the
# programs stay in the tree; tests/package builds a consumer against the installed tree.
include(CMakePackageConfigHelpers)

set(BODYSCHEMA_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/bodyschema)
set(bodyschema_exported bodyschema_dsp bodyschema_hal bodyschema_app)
if(TARGET bodyschema_metrics)
  list(APPEND bodyschema_exported bodyschema_metrics)
endif()

# Headers under include/bodyschema/ (dsp/, hal/, app/ there), so that a shared prefix or
# sysroot with a vendor's hal/ does not clash; the exported include directory is
# include/bodyschema, so #include "dsp/..." reads as in the tree.
install(TARGETS ${bodyschema_exported} EXPORT bodyschemaTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/dsp/include/ ${PROJECT_SOURCE_DIR}/hal/include/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/bodyschema FILES_MATCHING PATTERN "*.hpp")
install(FILES ${PROJECT_SOURCE_DIR}/firmware/app/application.hpp
              ${PROJECT_SOURCE_DIR}/firmware/app/schema_text.hpp
              ${PROJECT_SOURCE_DIR}/firmware/app/schema_text_sink.hpp
              ${PROJECT_SOURCE_DIR}/firmware/app/event_csv_sink.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/bodyschema/app)
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/bodyschema)

install(EXPORT bodyschemaTargets NAMESPACE bodyschema:: DESTINATION ${BODYSCHEMA_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/bodyschemaConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/bodyschemaConfig.cmake
                              INSTALL_DESTINATION ${BODYSCHEMA_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/bodyschemaConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/bodyschemaConfig.cmake
              ${PROJECT_BINARY_DIR}/bodyschemaConfigVersion.cmake
        DESTINATION ${BODYSCHEMA_INSTALL_CMAKEDIR})
