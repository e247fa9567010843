# Benchmarks of the dsmc module.
