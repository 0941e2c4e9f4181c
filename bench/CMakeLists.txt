# C++ benchmarks (issue #6), off in the Python package build: cmake -DUMDMS_BENCH=ON. See README,
# "C++ benchmarks".
add_executable(bench_shooting cpp/bench_shooting.cpp)
target_link_libraries(bench_shooting PRIVATE umdms_core)
