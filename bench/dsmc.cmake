# Benchmarks of the dsmc module.
riser_add_bench(bench_dsmc SOURCES bench_dsmc.cpp LIBS riser_solver)
