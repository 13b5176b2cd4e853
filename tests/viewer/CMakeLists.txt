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
  DEPS hannibal::cluster hannibal::transport hannibal::viewer ZLIB::ZLIB PkgConfig::HTTPLIB
       nlohmann_json::nlohmann_json NO_DISCOVERY)
target_compile_definitions(viewer_browser_test PRIVATE
  HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}" HANNIBAL_BIN="$<TARGET_FILE:hannibal>"
  HANNIBAL_VIEWER_TESTS="${CMAKE_CURRENT_SOURCE_DIR}" HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios")
add_dependencies(viewer_browser_test hannibal hannibal_viewer_web physics_server bus_emulator
  body_process leg_process)
add_test(NAME viewer.browser COMMAND viewer_browser_test --gtest_filter=Browser.*)
set_tests_properties(viewer.browser PROPERTIES LABELS "viewer;browser" TIMEOUT 240 PROCESSORS 2
  RESOURCE_LOCK chromium SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
# `hannibal launch --in-process --view`: the stream to the end, the bytes unchanged.
add_test(NAME viewer.live COMMAND viewer_browser_test --gtest_filter=LiveView.StreamFollows*)
set_tests_properties(viewer.live PROPERTIES LABELS viewer TIMEOUT 120)
# `hannibal launch --view --mode realtime` on the cluster: the stream is telemetry.csv, and
# the progress line shows the URL.
add_test(NAME viewer.live_cluster COMMAND viewer_browser_test --gtest_filter=LiveView.ClusterRealtime*)
hannibal_cluster_properties(live_cluster 1)
set_tests_properties(viewer.live_cluster PROPERTIES LABELS viewer TIMEOUT 180 ${live_cluster})
# The page's controls: a realtime cluster run driven through POST /api/control, and an
# in-process run that refuses it.
add_test(NAME viewer.live_drive COMMAND viewer_browser_test --gtest_filter=LiveDrive.*)
hannibal_cluster_properties(live_drive_cluster 1)
set_tests_properties(viewer.live_drive PROPERTIES LABELS viewer TIMEOUT 180 ${live_drive_cluster})

# `hannibal view` on what is not a run directory: exit 2 (bad input), the path and what is
# missing on stderr, no server started.
set(expect_exit ${CMAKE_SOURCE_DIR}/tests/launcher/expect_exit.cmake)
foreach(case IN ITEMS "no_such_dir|${CMAKE_CURRENT_BINARY_DIR}/no_such_run|no_such_run: not a run directory (no such directory)"
                      "no_scenario|${CMAKE_CURRENT_SOURCE_DIR}|: not a run directory: scenario.yaml is missing")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 dir)
  list(GET parts 2 text)
  add_test(NAME viewer.cli.bad_run_dir.${name} COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:hannibal> -DSUBCOMMAND=view -DARG=${dir} -DEXPECT_RC=2
    "-DEXPECT_TEXT=${text}" -P ${expect_exit})
  set_tests_properties(viewer.cli.bad_run_dir.${name} PROPERTIES LABELS viewer TIMEOUT 30)
endforeach()
# The telemetry is what the page needs most: a directory with a scenario but no telemetry.
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/no_telemetry_run)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/no_telemetry_run/scenario.yaml "name: empty\n")
add_test(NAME viewer.cli.bad_run_dir.no_telemetry COMMAND ${CMAKE_COMMAND}
  -DCMD=$<TARGET_FILE:hannibal> -DSUBCOMMAND=view -DARG=${CMAKE_CURRENT_BINARY_DIR}/no_telemetry_run
  -DEXPECT_RC=2 "-DEXPECT_TEXT=no_telemetry_run: not a run directory: telemetry.csv is missing"
  -P ${expect_exit})
set_tests_properties(viewer.cli.bad_run_dir.no_telemetry PROPERTIES LABELS viewer TIMEOUT 30)
