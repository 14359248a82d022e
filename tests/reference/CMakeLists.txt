add_library(bodyschema_reference STATIC batch_reference.cpp)
target_include_directories(bodyschema_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
bodyschema_warnings(bodyschema_reference)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/batch_reference_test.cpp)
  bodyschema_test(batch_reference_test SOURCES batch_reference_test.cpp
    LABELS "unit;reference" LIBS bodyschema_reference)
endif()
