# Warning flags and sanitizers, applied through an interface target so that generated
# code (idlc output) can stay outside them.
add_library(hannibal_warnings INTERFACE)
add_library(hannibal::warnings ALIAS hannibal_warnings)
target_compile_options(hannibal_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wconversion -Wsign-conversion
  -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
if(HANNIBAL_WERROR)
  target_compile_options(hannibal_warnings INTERFACE -Werror)
endif()

# The fuzz build (scripts/fuzz-smoke, tests/fuzz/): every library is instrumented for
# libFuzzer's coverage and runs under ASan and UBSan, so that the fuzzer explores the
# project's code and any memory error or undefined behaviour is a crash.
option(HANNIBAL_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)
if(HANNIBAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HANNIBAL_FUZZ=ON needs clang (CC=clang CXX=clang++), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT HANNIBAL_SANITIZE STREQUAL "")
    message(FATAL_ERROR "HANNIBAL_FUZZ=ON brings its own sanitizers; leave HANNIBAL_SANITIZE empty")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(HANNIBAL_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address)
elseif(HANNIBAL_SANITIZE STREQUAL "undefined")
  add_compile_options(-fsanitize=undefined -fno-sanitize-recover=all)
  add_link_options(-fsanitize=undefined)
elseif(HANNIBAL_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
elseif(NOT HANNIBAL_SANITIZE STREQUAL "")
  message(FATAL_ERROR "HANNIBAL_SANITIZE='${HANNIBAL_SANITIZE}': expected address, undefined, thread or empty")
endif()

# hannibal_add_library(NAME folder SOURCES ... DEPS ...): one library per folder with
# an alias hannibal::<folder> and public headers in <folder>/include.
function(hannibal_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(hannibal_${name} ${ARG_SOURCES})
  add_library(hannibal::${name} ALIAS hannibal_${name})
  target_include_directories(hannibal_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(hannibal_${name} PUBLIC ${ARG_DEPS} PRIVATE hannibal::warnings ${ARG_PRIVATE_DEPS})
  set_target_properties(hannibal_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# hannibal_add_executable(NAME SOURCES ... DEPS ...)
function(hannibal_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE hannibal::warnings ${ARG_DEPS})
endfunction()

# hannibal_add_test(NAME SOURCES ... DEPS ... [LABELS label] [TIMEOUT s] [TEST_PREFIX p] [NO_DISCOVERY])
# TEST_PREFIX is prepended to every discovered test name (so that `ctest -R <folder>` finds them).
# NO_DISCOVERY: the caller registers the ctest entries (hannibal_discover_tests, add_test).
function(hannibal_add_test name)
  cmake_parse_arguments(ARG "NO_DISCOVERY" "TIMEOUT;LABELS;TEST_PREFIX" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE hannibal::warnings GTest::gtest GTest::gtest_main ${ARG_DEPS})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  if(NOT ARG_NO_DISCOVERY)
    hannibal_discover_tests(${name} TIMEOUT ${ARG_TIMEOUT} LABELS ${ARG_LABELS} TEST_PREFIX "${ARG_TEST_PREFIX}")
  endif()
endfunction()

# Cluster tests start processes that talk over DDS: a cluster (nine processes) or a few
# transport peers. A lockstep cluster is a pipeline (physics, then the seven controllers,
# then the bus, each waiting for the others; physics is ~97 % of the work): measured, it
# keeps about one core busy (2.9 s CPU in 3.3 s wall for 10 s sim), so each declares
# PROCESSORS 1 per cluster. What starves a cluster past its wall-clock deadline is other
# clusters on the same cores, so all of them take one RESOURCE_LOCK: at most one cluster
# runs at a time however large `ctest --parallel N` is (the machine this is built for has
# two cores), and single-process tests fill the other slots.
set(HANNIBAL_CLUSTER_LOCK hannibal_cluster)
set(HANNIBAL_CLUSTER_PROCESSORS 1 CACHE STRING "ctest PROCESSORS a cluster test declares per cluster")
# Sets `out` to the test properties for a test that runs `clusters` clusters at once.
function(hannibal_cluster_properties out clusters)
  math(EXPR processors "${HANNIBAL_CLUSTER_PROCESSORS} * ${clusters}")
  set(${out} PROCESSORS ${processors} RESOURCE_LOCK ${HANNIBAL_CLUSTER_LOCK} PARENT_SCOPE)
endfunction()

# hannibal_discover_tests(TARGET [FILTER gtest-filter] [CLUSTERS n] [LABELS label] [TIMEOUT s]
#                         [TEST_PREFIX p]):
# one ctest entry per gtest test matching FILTER; CLUSTERS n marks them as cluster tests.
# One label only: gtest_discover_tests flattens a list-valued property, so a second label
# would be read as a property name.
function(hannibal_discover_tests target)
  cmake_parse_arguments(ARG "" "FILTER;CLUSTERS;TIMEOUT;LABELS;TEST_PREFIX" "" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  set(properties TIMEOUT ${ARG_TIMEOUT})
  if(ARG_LABELS)
    list(APPEND properties LABELS ${ARG_LABELS})
  endif()
  if(ARG_CLUSTERS)
    hannibal_cluster_properties(cluster ${ARG_CLUSTERS})
    list(APPEND properties ${cluster})
  endif()
  set(filter)
  if(ARG_FILTER)
    set(filter TEST_FILTER ${ARG_FILTER})
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 ${filter} TEST_PREFIX "${ARG_TEST_PREFIX}" PROPERTIES ${properties})
endfunction()
