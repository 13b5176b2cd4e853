hannibal_add_test(cluster_test SOURCES test_control.cpp test_sample_checks.cpp test_spawn.cpp test_drive.cpp DEPS hannibal::cluster LABELS cluster)
