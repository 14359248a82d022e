# The installed package as another project meets it: `cmake --install` of this build
# into a scratch prefix, then tests/package/consumer (find_package(bodyschema) and the
# exported targets only) configured, built and run against it; and the source tree
# added to another project with add_subdirectory (tests/package/subdirectory), the same
# program built from it (label "package").
# Not in sanitizer builds: the installed libraries would need the consumer to link the
# sanitizer runtimes too. There the tests are registered to say so and skip (exit 77).
# consumer_test.cmake's arguments, host and cross alike.
set(consumer_test_args
    -DBUILD_DIR=${PROJECT_BINARY_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
    -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DGENERATOR=${CMAKE_GENERATOR}
    -DLIBDIR=${CMAKE_INSTALL_LIBDIR} -DBINDIR=${CMAKE_INSTALL_BINDIR}
    -DDATADIR=${CMAKE_INSTALL_DATADIR} -DINCLUDEDIR=${CMAKE_INSTALL_INCLUDEDIR})
if(CMAKE_CROSSCOMPILING)
  if(NOT BODYSCHEMA_INSTALL)
    message(STATUS "tests/package: package_consumer_cross not registered: BODYSCHEMA_INSTALL is OFF")
    return()
  endif()
  # The cross build's package: a firmware project of someone else's, configured with the
  # same toolchain file, builds the consumer image against it (not run: its startup and
  # linker script would be a board's).
  add_test(NAME package_consumer_cross
           COMMAND ${CMAKE_COMMAND} ${consumer_test_args} -DWITH_CLI=OFF
                   -DTOOLCHAIN=${CMAKE_TOOLCHAIN_FILE}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
  set_tests_properties(package_consumer_cross PROPERTIES LABELS "target;package" TIMEOUT 300)
  return()
endif()
if(BODYSCHEMA_SANITIZE OR NOT BODYSCHEMA_INSTALL)
  if(BODYSCHEMA_SANITIZE)
    set(why "a sanitizer build: the installed libraries would need the consumer to link the sanitizer runtimes; the release build tests the package")
  else()
    set(why "BODYSCHEMA_INSTALL is OFF: this build has no install rules")
  endif()
  foreach(name package_consumer package_subdirectory)
    add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E env sh -c "echo '${name}: skipped: ${why}'; exit 77")
    set_tests_properties(${name} PROPERTIES LABELS "package;integration" SKIP_RETURN_CODE 77)
  endforeach()
  return()
endif()
add_test(NAME package_consumer
         COMMAND ${CMAKE_COMMAND} ${consumer_test_args} -DWITH_CLI=$<TARGET_EXISTS:bodyschema>
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
set_tests_properties(package_consumer PROPERTIES LABELS "package;integration" TIMEOUT 300)

# The add_subdirectory way compiles the core again (about 25 s on 2 cores).
add_test(NAME package_subdirectory
         COMMAND ${CMAKE_COMMAND}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/subdirectory-work
                 -DPROJECT_DIR=${CMAKE_CURRENT_SOURCE_DIR}/subdirectory
                 -DBODYSCHEMA_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/subdirectory_test.cmake)
# Its nested build runs several compilers at once: ctest counts it as two.
set_tests_properties(package_subdirectory PROPERTIES LABELS "package;integration" TIMEOUT 600 PROCESSORS 2)
