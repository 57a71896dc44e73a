cmake_minimum_required(VERSION 3.8)
project(agb_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

# Building against the ROS 2 Jazzy PyPI wheels (not a normal Jazzy install):
# the exported *__rosidl_generator_py targets of the wheels hard-code the
# include path of the machine that built them. AGB_PYPI_WHEELS=ON (set by
# scripts/setup.sh) re-points them at this interpreter's headers. In a normal
# colcon workspace the option is OFF and nothing below runs.

set(msg_files
  "msg/DiscDisplacement.msg"
  "msg/ValveCommand.msg"
  "msg/ValveState.msg"
  "msg/RotorSpeed.msg"
  "msg/SpeedCommand.msg"
  "msg/ImpactForce.msg"
  "msg/BearingState.msg"
  "msg/ModalEstimate.msg"
  "msg/ControllerStatus.msg"
  "msg/LoopTag.msg"
  "msg/LoopPeer.msg"
  "msg/PlantStatus.msg"
)
set(srv_files
  "srv/TriggerImpact.srv"
  "srv/RunIdentification.srv"
  "srv/SetControllerMode.srv"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  DEPENDENCIES builtin_interfaces std_msgs
)

# Building against the ROS 2 Jazzy PyPI wheels (not a normal Jazzy install):
# the exported *__rosidl_generator_py targets of the wheels hard-code the
# include path of the machine that built them. AGB_PYPI_WHEELS=ON (set by
# scripts/setup.sh) re-points them at this interpreter's headers. In a normal
# colcon workspace the option is OFF and nothing below runs.
option(AGB_PYPI_WHEELS "Build against ROS 2 wheels from PyPI" OFF)
if(AGB_PYPI_WHEELS)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
  get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_tgt ${_imported})
    if(_tgt MATCHES "__rosidl_generator_py$")
      set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
        "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endforeach()
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
