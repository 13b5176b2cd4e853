hannibal_add_test(viewer_test
  SOURCES viewer_test.cpp
  DEPS hannibal::viewer PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS viewer TEST_PREFIX viewer.)
target_compile_definitions(viewer_test PRIVATE
  HANNIBAL_VIEWER_WEB_DIR="${CMAKE_BINARY_DIR}/share/hannibal/web")
