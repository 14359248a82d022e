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
