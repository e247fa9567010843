# Tests of the gas module.
