# The stability map (docs/stability.md): a plain program that writes CSV files, not a benchmark.
add_executable(stability_map stability_map.cpp)
target_link_libraries(stability_map PRIVATE riser_coupled riser_casespec riser_warnings)
target_compile_definitions(stability_map PRIVATE RISER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
