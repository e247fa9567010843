# Sources of the dsmc module of riser_solver (merged into solver/CMakeLists.txt when stable).
target_sources(riser_solver PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/cell_sort.cpp
  ${CMAKE_CURRENT_LIST_DIR}/collision_dsmc.cpp
  ${CMAKE_CURRENT_LIST_DIR}/collision_nanbu.cpp
  ${CMAKE_CURRENT_LIST_DIR}/collision_ntc.cpp
  ${CMAKE_CURRENT_LIST_DIR}/scene_box.cpp
)
