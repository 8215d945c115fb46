cmake_minimum_required(VERSION 3.16)
project(seal_monitor_msgs NONE)
# rosidl generates C and C++ type support libraries.
enable_language(C CXX)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

# The .msg files sit directly in this folder (the repository's msg/), the .srv files in srv/.
# "<base>:<relative path>" tells rosidl the interface subfolder ("msg" or "srv") explicitly.
set(_repo_root "${CMAKE_CURRENT_SOURCE_DIR}/..")
set(_msg_files
  "${_repo_root}:msg/Waveform.msg"
  "${_repo_root}:msg/GapPrediction.msg"
  "${_repo_root}:msg/SealAlarm.msg"
  "${_repo_root}:msg/AlarmState.msg"
)
set(_srv_files
  "${CMAKE_CURRENT_SOURCE_DIR}:srv/AcknowledgeAlarm.srv"
  "${CMAKE_CURRENT_SOURCE_DIR}:srv/ResetAlarms.srv"
  "${CMAKE_CURRENT_SOURCE_DIR}:srv/ShelveAlarm.srv"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_msg_files}
  ${_srv_files}
  DEPENDENCIES builtin_interfaces std_msgs
)

# ROS 2 from PyPI wheels: the dependencies' exported *__rosidl_generator_py targets carry the
# wheel build machine's include dirs (/opt/python/cp311-cp311/include/python3.11 and its numpy
# include dir). Replace every include dir under /opt/python/ on the imported targets by this
# machine's Python and NumPy include dirs. A no-op with ROS 2 from apt (no such paths there).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
get_property(_imported_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _imported_targets)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _dirs)
    continue()
  endif()
  set(_fixed "")
  set(_changed FALSE)
  foreach(_dir IN LISTS _dirs)
    if(_dir MATCHES "^/opt/python/")
      set(_changed TRUE)
      list(APPEND _fixed ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    else()
      list(APPEND _fixed "${_dir}")
    endif()
  endforeach()
  if(_changed)
    list(REMOVE_DUPLICATES _fixed)
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
    message(STATUS "seal_monitor_msgs: replaced /opt/python/ include dirs of ${_target}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
