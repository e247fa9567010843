# Benchmarks of the gas module.
