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

# bench_pressure: riser's pressure methods against HYPRE's Struct solvers on the same systems.
# Needs HYPRE (Debian's libhypre-dev) and the MPI it is built with (Debian's OpenMPI).
find_package(MPI COMPONENTS C)
find_path(HYPRE_INCLUDE_DIR HYPRE_struct_ls.h PATH_SUFFIXES hypre)
find_library(HYPRE_LIBRARY NAMES HYPRE)
if(MPI_C_FOUND AND HYPRE_INCLUDE_DIR AND HYPRE_LIBRARY)
  riser_add_bench(bench_pressure SOURCES bench_pressure.cpp LIBS riser_solver)
  target_include_directories(bench_pressure SYSTEM PRIVATE ${HYPRE_INCLUDE_DIR})
  target_link_libraries(bench_pressure PRIVATE ${HYPRE_LIBRARY} MPI::MPI_C)
  # Only MPI's C interface: OpenMPI's and MPICH's mpi.h would otherwise pull in their C++ bindings.
  target_compile_definitions(bench_pressure PRIVATE OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)
else()
  message(STATUS "bench_pressure not built: needs MPI (C) and HYPRE (libhypre-dev)")
endif()
