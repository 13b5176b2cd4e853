hannibal_add_library(scenario
  SOURCES src/scenario.cpp src/parse.cpp src/yaml_input.cpp src/validate.cpp src/emit.cpp
          src/commands_csv.cpp
  DEPS hannibal::model yaml-cpp)
# yaml-cpp is public: yaml_input.hpp (the untrusted-YAML reader) is shared with the
# experiment files of `hannibal sweep`.
