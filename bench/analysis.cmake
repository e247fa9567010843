# Benchmarks of the analysis module.
riser_add_bench(bench_analysis SOURCES bench_analysis.cpp LIBS riser_analysis)
