hannibal_add_library(scenario
  SOURCES src/scenario.cpp src/parse.cpp src/emit.cpp
  DEPS hannibal::model
  PRIVATE_DEPS yaml-cpp)
# A libFuzzer target for the parser, when the compiler can build one.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(fuzz_scenario fuzz/fuzz_scenario.cpp)
  target_compile_options(fuzz_scenario PRIVATE -fsanitize=fuzzer,address)
  target_link_options(fuzz_scenario PRIVATE -fsanitize=fuzzer,address)
  target_link_libraries(fuzz_scenario PRIVATE hannibal::scenario)
endif()
