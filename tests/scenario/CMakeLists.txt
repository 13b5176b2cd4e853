hannibal_add_test(scenario_test SOURCES scenario_test.cpp bad_input_test.cpp validate_test.cpp
  commands_csv_test.cpp
  DEPS hannibal::scenario LABELS scenario)
target_compile_definitions(scenario_test PRIVATE HANNIBAL_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/scenarios"
  HANNIBAL_BAD_INPUT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad_input")
