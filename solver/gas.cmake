# Sources of the gas module of riser_solver (merged into solver/CMakeLists.txt when stable).
