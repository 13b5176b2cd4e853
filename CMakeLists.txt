cmake_minimum_required(VERSION 3.25)
# C as well as C++: idlc generates C sources for the DDS types.
project(hannibal VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# Release is RelWithDebInfo without the debug information (CI builds it, a quarter faster):
# -O2, since GCC 12 at -O3 reports a false -Wrestrict inside std::string (an error with
# -Werror).
string(REPLACE "-O3" "-O2" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")
string(REPLACE "-O3" "-O2" CMAKE_C_FLAGS_RELEASE "${CMAKE_C_FLAGS_RELEASE}")

option(HANNIBAL_WERROR "Treat warnings as errors" OFF)
set(HANNIBAL_SANITIZE "" CACHE STRING "Sanitizer: address, undefined, thread or empty")
set_property(CACHE HANNIBAL_SANITIZE PROPERTY STRINGS "" address undefined thread)
include(CTest)  # defines BUILD_TESTING (ON by default)

# Every executable lands in build/bin/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(HannibalOptions)
include(HannibalDependencies)

# Dependencies point downward only (docs/architecture.md): idl, behavior, model at the
# bottom; transport (pure DDS), scenario and controller above them; lockstep (the one tick
# loop, no DDS) above scenario; the physics and bus stages above lockstep; cluster (Hannibal
# over DDS) above transport and lockstep; the four processes above those; the viewer (the
# web page of a run directory) above the stages; launcher on top.
add_subdirectory(idl)
add_subdirectory(behavior)
add_subdirectory(model)
add_subdirectory(scenario)
add_subdirectory(transport)
add_subdirectory(lockstep)
foreach(dir controller physics_server bus_emulator cluster leg_process body_process viewer launcher)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(HANNIBAL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
