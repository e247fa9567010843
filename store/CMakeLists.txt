# riser_store: durable state (SQLite queue and metrics) and result files (HDF5, XDMF).
add_library(riser_store
  sqlite_db.cpp
)
target_include_directories(riser_store PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_store PUBLIC SQLite::SQLite3 PRIVATE riser_warnings)
