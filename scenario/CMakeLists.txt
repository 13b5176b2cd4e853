hannibal_add_library(scenario
  SOURCES src/scenario.cpp src/parse.cpp src/yaml_input.cpp src/validate.cpp src/emit.cpp
  DEPS hannibal::model
  PRIVATE_DEPS yaml-cpp)
