hannibal_add_test(controller_node_test SOURCES test_node_bus.cpp DEPS hannibal::controller LABELS controller)
