# Tests of the analysis module.
