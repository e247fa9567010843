# Google Benchmark programs; run them by hand (they are not tests). docs/performance.md has the
# commands and the current figures.
# riser_add_bench(<name> SOURCES <files...> LIBS <targets...>)
function(riser_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark riser_warnings)
endfunction()

riser_add_bench(bench_gas SOURCES bench_gas.cpp LIBS riser_coupled)
riser_add_bench(bench_parcels SOURCES bench_parcels.cpp LIBS riser_solver)
riser_add_bench(bench_dsmc SOURCES bench_dsmc.cpp LIBS riser_solver)
# bench_context.h prints the build's instruction-set level.
target_compile_definitions(bench_dsmc PRIVATE RISER_BUILD_ISA="${RISER_ISA_LEVEL}")
riser_add_bench(bench_analysis SOURCES bench_analysis.cpp LIBS riser_analysis)

if(RISER_WITH_SERVICE)
  # The coupled riser step on the loaded demo riser at several parcel weights.
  riser_add_bench(bench_riser SOURCES bench_riser.cpp LIBS riser_coupled riser_casespec)
  target_compile_definitions(bench_riser PRIVATE RISER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                RISER_BUILD_ISA="${RISER_ISA_LEVEL}")
  # Metric queries and submissions on loopback.
  riser_add_bench(bench_service SOURCES bench_service.cpp LIBS riser_server)
  target_compile_definitions(bench_service PRIVATE RISER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # The stability map (docs/stability.md): a plain program that writes CSV files, not a benchmark.
  add_executable(stability_map stability_map.cpp)
  target_link_libraries(stability_map PRIVATE riser_coupled riser_casespec riser_warnings)
  target_compile_definitions(stability_map PRIVATE RISER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
