# Performance benchmarks (Google Benchmark). Run by hand, never as tests; see docs/benchmarks.md.
add_executable(bench_dem bench_dem.cpp)
demcal_set_warnings(bench_dem)
target_link_libraries(bench_dem PRIVATE demcal::dem benchmark::benchmark)
