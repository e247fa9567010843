# Service benchmarks (issue 7): metric queries and submissions on loopback.
riser_add_bench(bench_service SOURCES bench_service.cpp LIBS riser_server)
target_compile_definitions(bench_service PRIVATE RISER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
