# cmake -P script for the package_consumer test (tests/package/CMakeLists.txt): install,
# configure the consumer against the prefix alone, build it, run it. Each step's failure
# names the step and shows its output.
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(step name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "package_consumer: ${name} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "package_consumer: ${name}: ok")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

step(install ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
set(include ${INCLUDEDIR}/bodyschema)
foreach(f ${LIBDIR}/cmake/bodyschema/bodyschemaConfig.cmake ${include}/dsp/body_schema_estimator.hpp
          ${include}/hal/sample_source.hpp ${include}/app/application.hpp)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "package_consumer: the install has no ${f}")
  endif()
endforeach()
# Every installed header compiles on its own against the installed tree: one
# translation unit each, built with the consumer.
file(GLOB_RECURSE headers RELATIVE ${prefix}/${include} ${prefix}/${include}/*.hpp)
list(LENGTH headers header_count)
if(header_count LESS 20)
  message(FATAL_ERROR "package_consumer: only ${header_count} headers installed: ${headers}")
endif()
foreach(h ${headers})
  string(MAKE_C_IDENTIFIER ${h} id)
  file(WRITE ${WORK_DIR}/headers/${id}.cpp "#include \"${h}\"\n")
endforeach()
# Only the prefix on the search path: nothing of the source or build tree is visible.
# TOOLCHAIN (the cross build): the consumer is configured with the same toolchain file
# and its image is built, not run.
if(TOOLCHAIN)
  set(compiler -DCMAKE_TOOLCHAIN_FILE=${TOOLCHAIN})
else()
  set(compiler -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
endif()
step(configure ${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
     ${compiler} -DCMAKE_BUILD_TYPE=Release
     -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
     -DHEADER_UNIT_DIR=${WORK_DIR}/headers -DHEADER_UNIT_COUNT=${header_count})
step(build ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
if(TOOLCHAIN)
  if(NOT EXISTS ${WORK_DIR}/build/sweep_consumer)
    message(FATAL_ERROR "package_consumer: the cross build made no sweep_consumer image")
  endif()
  message(STATUS "package_consumer_cross: image built: ${WORK_DIR}/build/sweep_consumer, ${header_count} installed headers compiled one by one")
  return()
endif()
step(run ${WORK_DIR}/build/sweep_consumer)
message(STATUS "${step_output}")
message(STATUS "package_consumer: ${header_count} installed headers compiled one by one")
# The installed command line reads its installed scenarios, not the source tree's: a
# scenario that exists only in the prefix runs. (WITH_CLI: the build has the program.)
if(NOT EXISTS ${prefix}/${DATADIR}/doc/bodyschema/LICENSE)
  message(FATAL_ERROR "package_consumer: the install has no ${DATADIR}/doc/bodyschema/LICENSE")
endif()
if(WITH_CLI)
  set(scenarios ${prefix}/${DATADIR}/bodyschema/scenarios)
  foreach(f ${BINDIR}/bodyschema ${DATADIR}/bodyschema/scenarios/ia_avoid.toml)
    if(NOT EXISTS ${prefix}/${f})
      message(FATAL_ERROR "package_consumer: the install has no ${f}")
    endif()
  endforeach()
  file(READ ${scenarios}/ia_avoid.toml text)
  string(REPLACE "name = \"ia_avoid\"" "name = \"installed_only\"" text "${text}")
  file(WRITE ${scenarios}/installed_only.toml "${text}")
  step(installed_cli ${CMAKE_COMMAND} -E env --unset=BODYSCHEMA_SCENARIO_DIR
       ${prefix}/${BINDIR}/bodyschema run installed_only --steps 200 --no-progress)
  if(NOT step_output MATCHES "installed_only")
    message(FATAL_ERROR "package_consumer: bodyschema run installed_only printed no result:\n${step_output}")
  endif()
endif()
