# Tests of the parcels module.
