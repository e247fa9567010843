# Tests of the dsmc module.
