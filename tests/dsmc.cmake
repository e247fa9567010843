# Tests of the dsmc module.
riser_add_test(collision_hard_sphere_test SOURCES collision_hard_sphere_test.cpp LIBS riser_solver)
riser_add_test(dsmc_sort_test SOURCES dsmc_sort_test.cpp LIBS riser_solver)
riser_add_test(dsmc_box_test SOURCES dsmc_box_test.cpp LIBS riser_solver)
riser_add_test(dsmc_guard_bound_test SOURCES dsmc_guard_bound_test.cpp LIBS riser_solver)
riser_add_test(dsmc_dense_rate_test SOURCES dsmc_dense_rate_test.cpp LIBS riser_solver)
