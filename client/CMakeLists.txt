# riser_client: the `riser` CLI's commands (a library so tests can call them), one file per
# command in commands/; main.cpp registers them all and runs the one the command line names.
add_library(riser_client
  command_list.cpp
  connection.cpp
  format.cpp
  commands/validate.cpp
  commands/analyze.cpp
  commands/report.cpp
  commands/reproduce.cpp
  commands/submit.cpp
  commands/status.cpp
  commands/watch.cpp
  commands/runs.cpp
  commands/cancel.cpp
  commands/metrics.cpp
  commands/ensemble.cpp
  commands/download.cpp
)
target_compile_definitions(riser_client PRIVATE
  RISER_REPORT_SCRIPT_PATH="${PROJECT_SOURCE_DIR}/client/report/riser_report.py")
target_include_directories(riser_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_client PUBLIC riser_casespec riser_analysis riser_rpc riser_worker CLI11::CLI11
                      PRIVATE riser_warnings)

add_executable(riser main.cpp)
target_link_libraries(riser PRIVATE riser_client CLI11::CLI11 riser_warnings)
