# Unit tests mirror the source folders; tests/integration runs real clusters.
foreach(dir behavior model transport scenario lockstep cluster controller physics_server bus_emulator leg_process body_process viewer launcher integration multihost)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The dependency rule of docs/architecture.md §1, checked on the sources.
add_test(NAME architecture.layering COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-layers)
set_tests_properties(architecture.layering PROPERTIES LABELS architecture)
