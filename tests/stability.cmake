# Stability boundaries of drag integration, DSMC and the gas step, and the guards (docs/stability.md).
riser_add_test(stability_test SOURCES stability_test.cpp
               LIBS riser_coupled riser_casespec)
