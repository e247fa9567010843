# End-to-end tests (issue 7): a real riser-server and real riser-worker processes on loopback.
