# Benchmarks: speed goals are met here, beside a baseline in the same run, never as
# timed pass/fail tests. The "bench" CTest label only checks that they run.
find_package(benchmark REQUIRED)
add_executable(dsp_bench dsp_bench.cpp)
target_link_libraries(dsp_bench PRIVATE bodyschema::dsp bodyschema_reference benchmark::benchmark)
target_include_directories(dsp_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
bodyschema_warnings(dsp_bench)
add_test(NAME dsp_bench_smoke COMMAND dsp_bench --benchmark_min_time=0.01
  --benchmark_filter=BM_Incremental/0|BM_BatchEveryTen/0|BM_MdsUpdate/12)
set_tests_properties(dsp_bench_smoke PROPERTIES LABELS "bench" TIMEOUT 300)

# The numpy baseline (tools/numpy_baseline.py): its fast forms against its loop version.
# (tools/deps.sh installs python3-numpy for the test suite; without it the test is left
# out, and configure says why.)
find_program(BODYSCHEMA_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(numpy_found FALSE)
if(BODYSCHEMA_PYTHON3)
  execute_process(COMMAND ${BODYSCHEMA_PYTHON3} -c "import numpy" RESULT_VARIABLE numpy_rc
                  OUTPUT_QUIET ERROR_QUIET)
  if(numpy_rc EQUAL 0)
    set(numpy_found TRUE)
  endif()
endif()
if(numpy_found)
  add_test(NAME numpy_baseline_check
    COMMAND ${BODYSCHEMA_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/numpy_baseline.py --check)
  set_tests_properties(numpy_baseline_check PROPERTIES LABELS "bench" TIMEOUT 120)
else()
  message(STATUS "numpy_baseline_check left out: /usr/bin/python3 with numpy not found "
                 "(tools/deps.sh sim installs python3-numpy)")
endif()
