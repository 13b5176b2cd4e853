hannibal_add_test(scenario_test SOURCES scenario_test.cpp DEPS hannibal::scenario LABELS scenario)
target_compile_definitions(scenario_test PRIVATE HANNIBAL_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/scenarios")
