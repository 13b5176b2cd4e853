hannibal_add_test(viewer_test
  SOURCES viewer_test.cpp
  DEPS hannibal::viewer PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS viewer TEST_PREFIX viewer.)
target_compile_definitions(viewer_test PRIVATE
  HANNIBAL_VIEWER_WEB_DIR="${CMAKE_BINARY_DIR}/share/hannibal/web")

# The page in headless Chromium (SwiftShader's software WebGL): one short in-process run,
# `hannibal view`, one browser. Skipped when chromium is not installed.
find_package(ZLIB REQUIRED)
hannibal_add_test(viewer_browser_test SOURCES browser_test.cpp live_test.cpp
  DEPS hannibal::cluster ZLIB::ZLIB PkgConfig::HTTPLIB nlohmann_json::nlohmann_json NO_DISCOVERY)
target_compile_definitions(viewer_browser_test PRIVATE
  HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}" HANNIBAL_BIN="$<TARGET_FILE:hannibal>"
  HANNIBAL_VIEWER_TESTS="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(viewer_browser_test hannibal hannibal_viewer_web)
add_test(NAME viewer.browser COMMAND viewer_browser_test --gtest_filter=Browser.*)
set_tests_properties(viewer.browser PROPERTIES LABELS "viewer;browser" TIMEOUT 240 PROCESSORS 2
  RESOURCE_LOCK chromium SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
# `hannibal launch --in-process --view`: the stream to the end, the bytes unchanged.
add_test(NAME viewer.live COMMAND viewer_browser_test --gtest_filter=LiveView.*)
set_tests_properties(viewer.live PROPERTIES LABELS viewer TIMEOUT 120)
