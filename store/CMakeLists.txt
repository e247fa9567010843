# riser_store: durable state (SQLite queue and metrics) and result files (HDF5, XDMF).
add_library(riser_store
  h5_file.cpp
  sqlite_db.cpp
  xdmf.cpp
)
target_include_directories(riser_store PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_store PUBLIC SQLite::SQLite3 HDF5::HDF5 PRIVATE riser_warnings)
