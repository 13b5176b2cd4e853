# The subsumption runtime: pure C++, no DDS, Bullet or yaml.
hannibal_add_library(behavior
  SOURCES src/afsm.cpp src/big_alloc.cpp src/builder.cpp src/resolve.cpp src/schedule.cpp src/emit.cpp
          src/network.cpp src/network_info.cpp)
target_compile_features(hannibal_behavior PUBLIC cxx_std_20)

# Installable and usable from other projects: find_package(hannibal) + hannibal::behavior.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(hannibal_behavior PROPERTIES EXPORT_NAME behavior
  INTERFACE_INCLUDE_DIRECTORIES
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>;$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
# The static library records its private warning target as a link-only dependency; export
# that (empty for consumers) interface target alongside.
install(TARGETS hannibal_behavior hannibal_warnings EXPORT hannibal-behavior-targets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT hannibal-behavior-targets NAMESPACE hannibal::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hannibal)
# A package config that loads every installed hannibal-*-targets.cmake beside it, so other
# components can add their own export sets to the same package.
set(_hb_config "${CMAKE_CURRENT_BINARY_DIR}/hannibalConfig.cmake")
file(WRITE "${_hb_config}"
  "file(GLOB _hannibal_targets \"\${CMAKE_CURRENT_LIST_DIR}/hannibal-*-targets.cmake\")\n"
  "foreach(_t IN LISTS _hannibal_targets)\n  include(\"\${_t}\")\nendforeach()\n")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/hannibalConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES "${_hb_config}" "${CMAKE_CURRENT_BINARY_DIR}/hannibalConfigVersion.cmake"
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hannibal)
