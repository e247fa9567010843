# Sources of the parcels module of riser_solver (merged into solver/CMakeLists.txt when stable).
target_sources(riser_solver PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/band_deposit.cpp
  ${CMAKE_CURRENT_LIST_DIR}/parcel_gather.cpp
  ${CMAKE_CURRENT_LIST_DIR}/parcel_push.cpp
  ${CMAKE_CURRENT_LIST_DIR}/parcel_series.cpp
  ${CMAKE_CURRENT_LIST_DIR}/scene_single_parcel.cpp
)
