# Benchmarks of the gas module.
riser_add_bench(bench_gas SOURCES bench_gas.cpp LIBS riser_coupled)
