# Tests of the gas module.
riser_add_test(gas_test
  SOURCES gas_channel_test.cpp gas_drag_coupling_test.cpp gas_les_test.cpp gas_solver_test.cpp
  LIBS riser_solver)
