# riser_solver: the LES-DSMC physics. Links neither gRPC, SQLite nor HDF5 (docs/architecture.md).
add_library(riser_solver
  # gas: LES on the MAC grid and its pressure projection (docs/gas.md)
  gas_pressure.cpp
  pressure_multigrid.cpp
  gas_solver.cpp
  scene_gas_channel.cpp
  # parcels: drag, rotation, walls, inflow, the gather and the deposits (docs/parcels.md)
  band_deposit.cpp
  drag_difelice.cpp
  parcel_gather.cpp
  parcel_push.cpp
  parcel_series.cpp
  scene_single_parcel.cpp
  # DSMC collisions (docs/dsmc.md)
  cell_sort.cpp
  collision_dsmc.cpp
  collision_nanbu.cpp
  collision_ntc.cpp
  scene_box.cpp
  # counter-based random numbers
  rng.cpp
)
target_include_directories(riser_solver PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_solver PUBLIC Eigen3::Eigen PRIVATE riser_warnings)
if(OpenMP_CXX_FOUND)
  target_link_libraries(riser_solver PUBLIC OpenMP::OpenMP_CXX)
endif()

# The coupled riser step and its sampling (docs/riser.md), on top of riser_solver.
add_library(riser_coupled
  riser_sampler.cpp
  riser_simulation.cpp
)
target_include_directories(riser_coupled PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_coupled PUBLIC riser_solver PRIVATE riser_warnings)

# The start-up check of the CPU against RISER_ISA_LEVEL, the level RISER_ISA resolves to (the
# top-level CMakeLists.txt links it into every executable). This one file is compiled for the
# x86-64 baseline, so that it can run anywhere.
add_library(riser_isa_check OBJECT isa_check.cpp)
target_compile_options(riser_isa_check PRIVATE -march=x86-64)
target_link_libraries(riser_isa_check PRIVATE riser_warnings)
if(RISER_ISA_LEVEL)
  target_compile_definitions(riser_isa_check PRIVATE RISER_ISA_NAME="${RISER_ISA_LEVEL}")
endif()
