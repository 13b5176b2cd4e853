# Every dependency comes from Debian's packages (scripts/bootstrap installs them).
find_package(PkgConfig REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
# HMAC-SHA256 of the agents' domain samples (launcher/agent_auth.hpp).
find_package(OpenSSL REQUIRED)
# Bullet has no CMake package in Debian; the double-precision build is used so that
# the 1 kHz multibody integration keeps its accuracy over long runs.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
find_package(benchmark QUIET)
# The viewer's HTTP server (libcpp-httplib-dev: the compiled library and its flags).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
