cmake_minimum_required(VERSION 3.16)
project(cp_walking_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# The PyPI ros-jazzy-* wheels were built in a manylinux container: their exported
# *__rosidl_generator_py targets carry INTERFACE_INCLUDE_DIRECTORIES under /opt/python/...
# that do not exist here. Drop those; rosidl_generator_py adds this interpreter's Python and
# NumPy include directories itself. (A no-op against a regular ROS 2 install.)
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t IN LISTS _imported)
  get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(_inc)
    set(_keep)
    foreach(_d IN LISTS _inc)
      if(_d MATCHES "^/opt/python/" AND NOT EXISTS "${_d}")
        continue()
      endif()
      list(APPEND _keep "${_d}")
    endforeach()
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_keep}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/FootPose.msg"
  "msg/Footstep.msg"
  "msg/ComHeightKnot.msg"
  "msg/FootstepPlan.msg"
  "msg/SolePose.msg"
  "msg/CpState.msg"
  "msg/CpCommand.msg"
  "msg/Fall.msg"
  DEPENDENCIES std_msgs geometry_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
