# The installed package as another project meets it: `cmake --install` of this build
# into a scratch prefix, then tests/package/consumer (find_package(bodyschema) and the
# exported targets only) configured, built and run against it; and the source tree
# added to another project with add_subdirectory (tests/package/subdirectory), the same
# program built from it (label "package").
# Not in sanitizer builds: the installed libraries would need the consumer to link the
# sanitizer runtimes too.
if(BODYSCHEMA_SANITIZE OR NOT BODYSCHEMA_INSTALL)
  message(STATUS "tests/package: skipped (BODYSCHEMA_SANITIZE=${BODYSCHEMA_SANITIZE}, BODYSCHEMA_INSTALL=${BODYSCHEMA_INSTALL})")
  return()
endif()
add_test(NAME package_consumer
         COMMAND ${CMAKE_COMMAND}
                 -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
                 -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DGENERATOR=${CMAKE_GENERATOR}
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
set_tests_properties(package_subdirectory PROPERTIES LABELS "package;integration" TIMEOUT 600)
