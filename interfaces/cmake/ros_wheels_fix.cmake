# The ROS 2 PyPI wheels were built in a manylinux container, and the CMake targets they
# export name /opt/python/cp3XX-cp3XX/... include directories that do not exist on a user's
# machine; CMake rejects those at generate time. Drop them from every imported target just
# before generation; this package's own Python targets still get the real include
# directories from FindPython3. A no-op on a regular ROS install.
if(CMAKE_VERSION VERSION_LESS 3.19)
  message(FATAL_ERROR "ros_wheels_fix.cmake needs CMake >= 3.19 (cmake_language(DEFER))")
endif()
function(_ros_wheels_drop_baked_includes)
  get_property(_tgts DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_t IN LISTS _tgts)
    get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(_inc AND "${_inc}" MATCHES "/opt/python/cp3")
      list(FILTER _inc EXCLUDE REGEX "^/opt/python/cp3")
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _ros_wheels_drop_baked_includes)
