# libFuzzer targets (HANNIBAL_FUZZ=ON, clang): the libraries they link are instrumented by
# cmake/HannibalOptions.cmake. Seed corpora are in corpus/<target>/; scripts/fuzz-smoke
# builds and runs them. yaml-cpp and the other Debian libraries are not instrumented.
function(hannibal_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE hannibal::warnings ${ARG_DEPS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

hannibal_add_fuzzer(fuzz_scenario SOURCES fuzz_scenario.cpp DEPS hannibal::scenario)
hannibal_add_fuzzer(fuzz_fault SOURCES fuzz_fault.cpp DEPS hannibal::scenario)
hannibal_add_fuzzer(fuzz_bus SOURCES fuzz_bus.cpp DEPS hannibal::bus_emulator)
hannibal_add_fuzzer(fuzz_samples SOURCES fuzz_samples.cpp DEPS hannibal::cluster)
