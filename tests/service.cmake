# Service tests (issue 7): queue database and in-process server.
