hannibal_add_test(cluster_test SOURCES test_control.cpp DEPS hannibal::cluster LABELS cluster)
