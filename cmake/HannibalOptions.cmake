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

# hannibal_add_test(NAME SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s] [TEST_PREFIX p])
# TEST_PREFIX is prepended to every discovered test name (so that `ctest -R <folder>` finds them).
function(hannibal_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;TEST_PREFIX" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE hannibal::warnings GTest::gtest GTest::gtest_main ${ARG_DEPS})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${ARG_TEST_PREFIX}"
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()
