# Benchmarks of the parcels module.
riser_add_bench(bench_parcels SOURCES bench_parcels.cpp LIBS riser_solver)
