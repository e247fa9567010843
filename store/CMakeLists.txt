# riser_store: durable state (SQLite queue and metrics) and result files (HDF5, XDMF).
# OpenSSL: random lease tokens and constant-time token comparison in the queue.
find_package(OpenSSL REQUIRED)
add_library(riser_store
  ensemble_h5.cpp
  h5_compare.cpp
  h5_file.cpp
  queue_db.cpp
  sqlite_db.cpp
  xdmf.cpp
)
target_include_directories(riser_store PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_store PUBLIC SQLite::SQLite3 HDF5::HDF5
                      PRIVATE riser_analysis OpenSSL::Crypto riser_warnings)
