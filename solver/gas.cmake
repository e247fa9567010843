# Sources of the gas module of riser_solver.
target_sources(riser_solver PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/gas_pressure.cpp
  ${CMAKE_CURRENT_LIST_DIR}/gas_solver.cpp
  ${CMAKE_CURRENT_LIST_DIR}/scene_gas_channel.cpp
)
