# One GoogleTest executable per module; ctest runs every TEST as its own case. Tests labelled
# "long" (the demo riser fixtures, the counting floor) are skipped by the sanitizer pass.
include(GoogleTest)

# riser_add_test(<name> SOURCES <files...> LIBS <targets...>)
function(riser_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main riser_warnings)
  target_compile_definitions(${name} PRIVATE RISER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()

# ---------------------------------------------------------------- solver: kernels and modules
riser_add_test(drag_test SOURCES drag_test.cpp LIBS riser_solver)
riser_add_test(rng_test SOURCES rng_test.cpp LIBS riser_solver)
# The kernels' bits in every build of x86-64-v3 or above (RISER_ISA): goldens of the AVX2 build.
riser_add_test(isa_bits_test SOURCES isa_bits_test.cpp LIBS riser_solver)
riser_add_test(gas_test
  SOURCES gas_channel_test.cpp gas_drag_coupling_test.cpp gas_les_test.cpp gas_solver_test.cpp
    pressure_multigrid_test.cpp
  LIBS riser_solver)
riser_add_test(parcel_test
  SOURCES
    parcel_drag_test.cpp
    parcel_interpolation_test.cpp
    parcel_wall_test.cpp
    parcel_rotation_test.cpp
    parcel_inflow_test.cpp
    parcel_coupling_test.cpp
    parcel_scene_test.cpp
  LIBS riser_solver)
# Coupled to the gas solver (solver/gas_solver.h): separate, so that parcel_test builds on its own.
riser_add_test(parcel_gas_test SOURCES parcel_gas_coupling_test.cpp LIBS riser_solver)
riser_add_test(collision_hard_sphere_test SOURCES collision_hard_sphere_test.cpp LIBS riser_solver)
riser_add_test(dsmc_sort_test SOURCES dsmc_sort_test.cpp LIBS riser_solver)
riser_add_test(dsmc_box_test SOURCES dsmc_box_test.cpp LIBS riser_solver)
riser_add_test(dsmc_guard_bound_test SOURCES dsmc_guard_bound_test.cpp LIBS riser_solver)
riser_add_test(dsmc_dense_rate_test SOURCES dsmc_dense_rate_test.cpp LIBS riser_solver)

# ---------------------------------------------------------------- analysis and store
riser_add_test(statistics_test SOURCES statistics_test.cpp LIBS riser_analysis)
riser_add_test(analysis_test
  SOURCES analysis_clusters_test.cpp analysis_spectrum_test.cpp analysis_wavelet_test.cpp
          analysis_signal_csv_test.cpp analysis_noise_null_test.cpp
  LIBS riser_analysis)
riser_add_test(sqlite_db_test SOURCES sqlite_db_test.cpp LIBS riser_store)
riser_add_test(h5_file_test SOURCES h5_file_test.cpp LIBS riser_store)

# ---------------------------------------------------------------- riser report and the tools
# The figure script on a synthetic result, and the C++ wrapper.
add_test(NAME ReportScript.FiguresAndPageFromSyntheticResult
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_test.py)
set_tests_properties(ReportScript.FiguresAndPageFromSyntheticResult PROPERTIES TIMEOUT 300
                     ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
riser_add_test(report_command_test
  SOURCES report_command_test.cpp ${PROJECT_SOURCE_DIR}/client/commands/report.cpp LIBS)
target_include_directories(report_command_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(report_command_test PRIVATE
  RISER_REPORT_SCRIPT_PATH="${PROJECT_SOURCE_DIR}/client/report/riser_report.py")
# The speed-accuracy ladder (tools/speed_accuracy.py, docs/speed_accuracy.md): the error, noise
# and Pareto arithmetic on synthetic HDF5 files (no server, ~2 s).
add_test(NAME SpeedAccuracy.ErrorArithmetic
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/speed_accuracy_test.py ErrorArithmetic)
set_tests_properties(SpeedAccuracy.ErrorArithmetic PROPERTIES TIMEOUT 120 LABELS speed_accuracy
                     ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# The house checks (tools/check_sources.py, run by deploy/run-tests.sh before the build): each
# rule against a planted violation and a near miss.
add_test(NAME HouseChecks.CheckerFindsPlantedViolations
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_sources_test.py)
set_tests_properties(HouseChecks.CheckerFindsPlantedViolations PROPERTIES TIMEOUT 60
                     ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# The convergence ladders (tools/convergence.py, docs/convergence.md): the criterion, the field
# quantities and the window ladder's probes on synthetic input (no server, ~1 s).
add_test(NAME Convergence.Arithmetic
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/convergence_test.py Arithmetic)
set_tests_properties(Convergence.Arithmetic PROPERTIES TIMEOUT 120 LABELS validation
                     ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# The validation tool (tools/validation.py, docs/validation.md): its arithmetic, no server.
add_test(NAME Validation.Arithmetic
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/validation_test.py Arithmetic)
set_tests_properties(Validation.Arithmetic PROPERTIES TIMEOUT 120 LABELS validation
                     ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")

if(NOT RISER_WITH_SERVICE)
  return()
endif()

# ---------------------------------------------------------------- case files and the CLI
riser_add_test(casespec_test
  SOURCES casespec_load_test.cpp casespec_validate_test.cpp casespec_derived_test.cpp
  LIBS riser_casespec)
riser_add_test(client_test SOURCES client_validate_test.cpp LIBS riser_client)
# `riser analyze` end to end, in-process and through the real executable.
riser_add_test(analysis_cli_test SOURCES analysis_cli_test.cpp LIBS riser_client)
target_compile_definitions(analysis_cli_test PRIVATE RISER_CLI_PATH="$<TARGET_FILE:riser>")
add_dependencies(analysis_cli_test riser)

# ---------------------------------------------------------------- the coupled riser
# Sub-models per scene: numbers, models.auto verdicts, dilute riser and dense box runs.
riser_add_test(submodels_test SOURCES submodels_test.cpp LIBS riser_casespec riser_coupled)
# A demo run's bits on 1 and 2 threads in every build of x86-64-v3 or above (RISER_ISA).
# The run's golden (run_bits_test) is of the Release build's code generation. A sanitizer build
# (or another build type) inlines and vectorises Eigen's code differently: its bits are its own
# (docs/determinism.md), so that test skips there, saying why. The kernels' goldens
# (isa_bits_test) hold in every build.
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT RISER_SANITIZE)
  set(RISER_GOLDEN_BITS_BUILD 1)
else()
  set(RISER_GOLDEN_BITS_BUILD 0)
endif()
riser_add_test(run_bits_test SOURCES run_bits_test.cpp LIBS riser_casespec riser_coupled)
target_compile_definitions(run_bits_test PRIVATE RISER_GOLDEN_BITS_BUILD=${RISER_GOLDEN_BITS_BUILD})
# The solver's restartable state: named entries, the earlier positional layout still read.
riser_add_test(checkpoint_layout_test SOURCES checkpoint_layout_test.cpp
               LIBS riser_casespec riser_coupled)
# Probes as instruments: windows, the box-car, the counting floor (solver/riser_sampler.h).
riser_add_test(probe_window_test SOURCES probe_window_test.cpp
               LIBS riser_casespec riser_coupled riser_analysis)
# Eq. (32) at a point over time and the collision bins on the DSMC's eps_s (Figs. 12-13).
riser_add_test(granular_sampling_test SOURCES granular_sampling_test.cpp
               LIBS riser_casespec riser_coupled)
# The counting floor against a riser of independent parcels (about 10 s on one core): Release
# pass only.
add_executable(probe_counting_test probe_counting_test.cpp)
target_link_libraries(probe_counting_test PRIVATE riser_casespec riser_coupled riser_analysis
                      GTest::gtest GTest::gtest_main riser_warnings)
target_compile_definitions(probe_counting_test PRIVATE RISER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(probe_counting_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS long TIMEOUT 600)
# Stability boundaries of drag integration, DSMC and the gas step, and the guards
# (docs/stability.md).
riser_add_test(stability_test SOURCES stability_test.cpp LIBS riser_coupled riser_casespec)

# The demo riser as a user runs it (shortened to 2.5 s): one riser-worker run as a ctest fixture,
# then the physics checks on its result. Labelled "long": the sanitizer pass skips it.
set(RISER_DEMO_RESULT ${CMAKE_CURRENT_BINARY_DIR}/riser_demo_run/demo.h5)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/riser_demo_run)
add_test(NAME RiserDemo.Run
         COMMAND $<TARGET_FILE:riser-worker> --case ${PROJECT_SOURCE_DIR}/cases/riser_demo.textproto
                 --set time.end_s=2.5 --set time.averaging_start_s=1.0 --threads 1 --quiet
                 --out ${RISER_DEMO_RESULT})
set_tests_properties(RiserDemo.Run PROPERTIES FIXTURES_SETUP riser_demo LABELS long TIMEOUT 1200)
# The same run at half the CFL number (about half the step) for the pressure-drop comparison;
# riser_demo_test finds it beside RISER_DEMO_RESULT.
set(RISER_DEMO_HALF_STEP_RESULT ${CMAKE_CURRENT_BINARY_DIR}/riser_demo_run/demo_half_step.h5)
add_test(NAME RiserDemo.RunHalfStep
         COMMAND $<TARGET_FILE:riser-worker> --case ${PROJECT_SOURCE_DIR}/cases/riser_demo.textproto
                 --set time.end_s=2.5 --set time.averaging_start_s=1.0
                 --set time.adaptive.cfl=0.25 --threads 1 --quiet
                 --out ${RISER_DEMO_HALF_STEP_RESULT})
set_tests_properties(RiserDemo.RunHalfStep PROPERTIES FIXTURES_SETUP riser_demo LABELS long
                     TIMEOUT 1200)
add_executable(riser_demo_test riser_demo_test.cpp)
target_link_libraries(riser_demo_test PRIVATE riser_store GTest::gtest GTest::gtest_main
                      riser_warnings)
target_include_directories(riser_demo_test PRIVATE ${PROJECT_SOURCE_DIR})
gtest_discover_tests(riser_demo_test DISCOVERY_TIMEOUT 60
                     PROPERTIES FIXTURES_REQUIRED riser_demo LABELS long
                                ENVIRONMENT "RISER_DEMO_RESULT=${RISER_DEMO_RESULT}")

# ---------------------------------------------------------------- the service
riser_add_test(worker_test SOURCES worker_local_run_test.cpp LIBS riser_worker)
# riser reproduce: results and ensemble averages re-run from their own files, and the comparison.
riser_add_test(reproduce_test SOURCES reproduce_test.cpp LIBS riser_worker)
# The lease loop's building blocks: local-run hooks, metric rows, and the rpc client helpers.
riser_add_test(worker_remote_test SOURCES worker_remote_test.cpp LIBS riser_worker)
riser_add_test(rpc_client_test SOURCES rpc_client_test.cpp LIBS riser_rpc)
riser_add_test(server_test SOURCES server_test.cpp LIBS riser_server)
# The queue database and the in-process server.
riser_add_test(queue_db_test SOURCES queue_db_test.cpp run_seed_test.cpp LIBS riser_server)
# spdlog: the server's start-up warnings are checked through a sink of the default logger.
find_package(spdlog CONFIG REQUIRED)
riser_add_test(service_test SOURCES service_test.cpp LIBS riser_server riser_client spdlog::spdlog)
# End to end: a real riser-server and real riser-worker processes on loopback. The test spawns
# the three binaries (their paths come from the build) in their own process groups; its files go
# under e2e/<test name> in this build folder.
riser_add_test(e2e_test SOURCES e2e_test.cpp LIBS riser_worker riser_proto)
add_dependencies(e2e_test riser-server riser-worker riser)
target_compile_definitions(e2e_test PRIVATE
  RISER_SERVER_BIN="$<TARGET_FILE:riser-server>"
  RISER_WORKER_BIN="$<TARGET_FILE:riser-worker>"
  RISER_CLI_BIN="$<TARGET_FILE:riser>"
  RISER_E2E_DIR="${CMAKE_CURRENT_BINARY_DIR}/e2e")

# ---------------------------------------------------------------- the tools through a local service
set(RISER_SERVICE_BINS
    "RISER_CLI_BIN=$<TARGET_FILE:riser>;RISER_SERVER_BIN=$<TARGET_FILE:riser-server>;RISER_WORKER_BIN=$<TARGET_FILE:riser-worker>")
# The speed-accuracy ladder: 3 rungs of the small e2e case x 2 seeds on riser-server + 2
# riser-workers started by the tool (and stopped by it; the test kills any leftover by the tool's
# pid file), then `analyze`. About 30 s on 2 cores in Release.
add_test(NAME SpeedAccuracy.TinyLadderThroughLocalService
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/speed_accuracy_test.py
                 TinyLadderThroughLocalService)
set_tests_properties(SpeedAccuracy.TinyLadderThroughLocalService PROPERTIES
  TIMEOUT 600 LABELS speed_accuracy
  ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR};${RISER_SERVICE_BINS};RISER_SA_TEST_DIR=${CMAKE_CURRENT_BINARY_DIR}/speed_accuracy")
# The convergence ladders through the service: two weights and two probe windows of the small e2e
# case x 2 seeds on riser-server + 2 riser-workers started by the tool, then `analyze` down to
# the verdicts, the table and the figures. About 10 s on 2 cores in Release.
add_test(NAME Convergence.TinyLadderThroughLocalService
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/convergence_test.py
                 TinyLadderThroughLocalService)
set_tests_properties(Convergence.TinyLadderThroughLocalService PROPERTIES
  TIMEOUT 600 LABELS validation
  ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR};${RISER_SERVICE_BINS};RISER_CV_TEST_DIR=${CMAKE_CURRENT_BINARY_DIR}/convergence")
# Stability from service runs (docs/stability.md): the DSMC expectations and failure parsing of
# tools/stability_service.py, then its short sweeps (drag step, DSMC, gas step with
# models.unguarded_stability_study, and the guarded refusals) through riser-server + 2
# riser-workers started by the tool, and `plot` into the build tree.
add_test(NAME StabilityService.Arithmetic
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/stability_service_test.py Arithmetic)
set_tests_properties(StabilityService.Arithmetic PROPERTIES
  TIMEOUT 60 LABELS stability ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
add_test(NAME StabilityService.ShortSweepThroughLocalService
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/stability_service_test.py
                 ShortSweepThroughLocalService)
set_tests_properties(StabilityService.ShortSweepThroughLocalService PROPERTIES
  TIMEOUT 600 LABELS stability
  ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR};${RISER_SERVICE_BINS};RISER_STAB_TEST_DIR=${CMAKE_CURRENT_BINARY_DIR}/stability_service")
# The validation in short: the small e2e riser at Ug 4.9 and 8.0 x 2 seeds through a local service
# started by the tool, then the document, its table, figures and convergence rows into the build
# tree (the real document comes from the full run, docs/validation.md).
add_test(NAME Validation.TinyValidationThroughLocalService
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/validation_test.py
                 TinyValidationThroughLocalService)
set_tests_properties(Validation.TinyValidationThroughLocalService PROPERTIES
  TIMEOUT 600 LABELS validation
  ENVIRONMENT "RISER_SOURCE_DIR=${PROJECT_SOURCE_DIR};${RISER_SERVICE_BINS};RISER_VAL_TEST_DIR=${CMAKE_CURRENT_BINARY_DIR}/validation")
