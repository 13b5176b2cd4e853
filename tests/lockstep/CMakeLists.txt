hannibal_add_test(lockstep_test SOURCES test_server.cpp test_lateness.cpp DEPS hannibal::lockstep LABELS lockstep)
