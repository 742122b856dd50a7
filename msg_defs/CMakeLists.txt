cmake_minimum_required(VERSION 3.21)
project(fuzzy_irl_ros_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RewardWeights.msg"
  "msg/IrlStatus.msg"
  "msg/FeatureExpectation.msg"
  "msg/IrlTask.msg"
  "msg/BatchAction.msg"
  "msg/BatchReset.msg"
  "msg/BatchState.msg"
  "srv/ResetWorld.srv"
  "srv/ConfigureBatch.srv"
  "action/RunIrl.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs action_msgs
)

# --- Workaround for ROS wheels from PyPI -------------------------------------
# About 20 *__rosidl_generator_pyExport.cmake files shipped in the ROS 2 wheels
# hard-code the Python include dirs of the container they were built in
# (/opt/python/cp3XX-cp3XX/include/python3.X). CMake then refuses to generate
# ("includes non-existent path"). Strip those entries from every imported target
# of this directory (after rosidl_generate_interfaces, which imports them) and
# add the include dirs of the Python we build against.
# Harmless on a regular apt/colcon ROS install (nothing matches /opt/python).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(_fir_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_tgt IN LISTS _fir_imported)
  get_target_property(_inc ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
  if(_inc)
    set(_clean "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _inc)
      if(_dir MATCHES "^/opt/python/")
        set(_changed TRUE)
      else()
        list(APPEND _clean "${_dir}")
      endif()
    endforeach()
    if(_changed)
      list(APPEND _clean ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
      list(REMOVE_DUPLICATES _clean)
      set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_clean}")
    endif()
  endif()
endforeach()
# ------------------------------------------------------------------------------

ament_export_dependencies(rosidl_default_runtime)
ament_package()
