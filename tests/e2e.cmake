# End-to-end tests (issue 7): a real riser-server and real riser-worker processes on loopback.
# The test spawns the three binaries (their paths come from the build) in their own process
# groups; its files go under e2e/<test name> in this build folder.
riser_add_test(e2e_test SOURCES e2e_test.cpp LIBS riser_worker riser_proto)
add_dependencies(e2e_test riser-server riser-worker riser)
target_compile_definitions(e2e_test PRIVATE
  RISER_SERVER_BIN="$<TARGET_FILE:riser-server>"
  RISER_WORKER_BIN="$<TARGET_FILE:riser-worker>"
  RISER_CLI_BIN="$<TARGET_FILE:riser>"
  RISER_E2E_DIR="${CMAKE_CURRENT_BINARY_DIR}/e2e")

# The lease loop's building blocks: local-run hooks, metric rows, and the rpc client helpers.
riser_add_test(worker_remote_test SOURCES worker_remote_test.cpp LIBS riser_worker)
riser_add_test(rpc_client_test SOURCES rpc_client_test.cpp LIBS riser_rpc)
