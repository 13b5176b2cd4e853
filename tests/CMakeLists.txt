# Unit tests mirror the source folders; tests/integration runs real clusters.
foreach(dir behavior model transport scenario lockstep cluster controller physics_server bus_emulator leg_process body_process launcher integration)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
