# Sources of the parcels module of riser_solver (merged into solver/CMakeLists.txt when stable).
