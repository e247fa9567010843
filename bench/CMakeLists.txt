# Google Benchmark programs; run them by hand (they are not tests).
# riser_add_bench(<name> SOURCES <files...> LIBS <targets...>)
function(riser_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark riser_warnings)
endfunction()
