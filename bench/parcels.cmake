# Benchmarks of the parcels module.
