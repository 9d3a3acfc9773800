find_package(benchmark REQUIRED)
add_executable(dloplan_bench_model model_benchmark.cpp)
target_link_libraries(dloplan_bench_model PRIVATE dloplan benchmark::benchmark fmt::fmt dloplan_warnings)
