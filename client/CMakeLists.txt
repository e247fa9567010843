# riser_client: the `riser` CLI's subcommands (a library so tests can call them); main.cpp parses flags.
add_library(riser_client
  validate_command.cpp
  analyze_command.cpp
  report_command.cpp
  service_commands.cpp
)
target_compile_definitions(riser_client PRIVATE
  RISER_REPORT_SCRIPT_PATH="${PROJECT_SOURCE_DIR}/client/report/riser_report.py")
target_include_directories(riser_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_client PUBLIC riser_casespec riser_analysis riser_rpc CLI11::CLI11
                      PRIVATE riser_warnings)

add_executable(riser main.cpp)
target_link_libraries(riser PRIVATE riser_client CLI11::CLI11 riser_warnings)
