# Service benchmarks (issue 7): metric queries and submissions on loopback.
