<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>seal_monitor_msgs</name>
  <version>0.1.0</version>
  <description>
    Messages and services of the seal_monitor mechanical-seal digital twin: measured waveform
    blocks (Waveform), the twin's predicted face gap (GapPrediction), alarm events (SealAlarm),
    the latched list of standing alarms (AlarmState) and the alarm-management services.
  </description>
  <maintainer email="maintainers@users.noreply.sealmonitor.example">seal_monitor maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
