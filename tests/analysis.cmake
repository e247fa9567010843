# Tests of the analysis module (ctest -R Analysis).
riser_add_test(analysis_test
  SOURCES analysis_clusters_test.cpp analysis_spectrum_test.cpp analysis_wavelet_test.cpp
          analysis_signal_csv_test.cpp analysis_noise_null_test.cpp
  LIBS riser_analysis)

# `riser analyze` end to end, in-process and through the real executable; needs the client.
if(RISER_WITH_SERVICE)
  riser_add_test(analysis_cli_test SOURCES analysis_cli_test.cpp LIBS riser_client)
  target_compile_definitions(analysis_cli_test PRIVATE RISER_CLI_PATH="$<TARGET_FILE:riser>")
  add_dependencies(analysis_cli_test riser)
endif()
