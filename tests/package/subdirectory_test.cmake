# cmake -P script for the package_subdirectory test (tests/package/CMakeLists.txt).
file(REMOVE_RECURSE ${WORK_DIR})
foreach(step configure build run)
  if(step STREQUAL configure)
    set(cmd ${CMAKE_COMMAND} -S ${PROJECT_DIR} -B ${WORK_DIR} -G ${GENERATOR}
            -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release
            -DBODYSCHEMA_SOURCE_DIR=${BODYSCHEMA_SOURCE_DIR})
  elseif(step STREQUAL build)
    set(cmd ${CMAKE_COMMAND} --build ${WORK_DIR} --target sweep_consumer)
  else()
    set(cmd ${WORK_DIR}/sweep_consumer)
  endif()
  execute_process(COMMAND ${cmd} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "package_subdirectory: ${step} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "package_subdirectory: ${step}: ok")
endforeach()
message(STATUS "${out}")
