# riser_analysis: probe-signal analysis on plain arrays (clusters, spectra, wavelets, statistics,
# the noise null model). Random123 (permutations) and Boost.Math (incomplete gamma) are
# header-only.
add_library(riser_analysis
  statistics.cpp
  clusters.cpp
  spectrum.cpp
  wavelet.cpp
  signal_csv.cpp
  noise_null.cpp
  signal_analysis.cpp
)
target_include_directories(riser_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_analysis PUBLIC Eigen3::Eigen PkgConfig::FFTW3 PRIVATE riser_warnings)
