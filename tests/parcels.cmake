# Tests of the parcels module.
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
