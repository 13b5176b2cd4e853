# The web viewer of a run directory (replay and live): the data model, the HTTP server
# (cpp-httplib from Debian) and the page (web/, copied beside build/bin as
# share/hannibal/web, the one root static files are served from besides three.js).
hannibal_add_library(viewer
  SOURCES src/run_data.cpp src/static_files.cpp src/server.cpp src/view_command.cpp
  DEPS hannibal::scenario hannibal::model
  PRIVATE_DEPS hannibal::controller hannibal::physics_server PkgConfig::HTTPLIB
               nlohmann_json::nlohmann_json Threads::Threads)

set(HANNIBAL_VIEWER_WEB_FILES index.html viewer.js viewer.css)
set(web_out ${CMAKE_BINARY_DIR}/share/hannibal/web)
set(web_copies)
foreach(f IN LISTS HANNIBAL_VIEWER_WEB_FILES)
  add_custom_command(OUTPUT ${web_out}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/web/${f} ${web_out}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/${f}
    COMMENT "viewer page: ${f}")
  list(APPEND web_copies ${web_out}/${f})
endforeach()
add_custom_target(hannibal_viewer_web ALL DEPENDS ${web_copies})
add_dependencies(hannibal_viewer hannibal_viewer_web)
