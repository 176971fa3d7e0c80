# Performance benchmarks (Google Benchmark). Run by hand, never as tests; see docs/benchmarks.md.
add_executable(bench_dem bench_dem.cpp)
demcal_set_warnings(bench_dem)
target_link_libraries(bench_dem PRIVATE demcal::dem benchmark::benchmark)

# The demcal half of bench/compare-lammps (writes the shared state, runs demcal on it).
add_executable(bench_lammps_state lammps_compare.cpp)
demcal_set_warnings(bench_lammps_state)
target_link_libraries(bench_lammps_state PRIVATE demcal::dem demcal_lammps_io)

# Ratios between engines run in turn in one process (thread counts, N), which cancel the speed
# drift of a shared machine; see docs/benchmarks.md.
add_executable(bench_interleaved bench_interleaved.cpp)
demcal_set_warnings(bench_interleaved)
target_link_libraries(bench_interleaved PRIVATE demcal::dem)

# The jamming point of frictional spheres against mu (run by hand; docs/benchmarks.md).
add_executable(bench_frictional_jamming frictional_jamming.cpp)
demcal_set_warnings(bench_frictional_jamming)
target_link_libraries(bench_frictional_jamming PRIVATE demcal::dem)
