# Sources of the dsmc module of riser_solver (merged into solver/CMakeLists.txt when stable).
