# Service tests (issue 7): queue database and in-process server.
riser_add_test(queue_db_test SOURCES queue_db_test.cpp run_seed_test.cpp LIBS riser_server)
riser_add_test(service_test SOURCES service_test.cpp LIBS riser_server riser_client)
