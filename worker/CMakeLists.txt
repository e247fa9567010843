# riser_worker: local runs (--case) and, with the service, the lease loop; main.cpp parses flags.
add_library(riser_worker
  checkpoint.cpp
  local_run.cpp
  progress.cpp
  lease_heartbeat.cpp
  remote_worker.cpp
  reproduce.cpp
  result_analysis.cpp
  result_metrics.cpp
  result_writer.cpp
)
target_include_directories(riser_worker PUBLIC ${PROJECT_SOURCE_DIR})
# The instruction set of the build, written into every result (the bits depend on it).
if(RISER_ISA_LEVEL)
  target_compile_definitions(riser_worker PRIVATE RISER_BUILD_ISA="${RISER_ISA_LEVEL}")
else()
  target_compile_definitions(riser_worker PRIVATE RISER_BUILD_ISA="compiler default")
endif()
target_link_libraries(riser_worker PUBLIC riser_casespec riser_coupled riser_analysis riser_store
                      riser_rpc PRIVATE riser_warnings)

add_executable(riser-worker main.cpp)
target_link_libraries(riser-worker PRIVATE riser_worker CLI11::CLI11 riser_warnings)
