<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for seal_monitor's tests and demo (FASTRTPS_DEFAULT_PROFILES_FILE).
  Fast announcements: a new participant announces itself 10 times at 50 ms and then every
  250 ms, so two processes on one machine match in well under a second instead of the 2-3 s a
  lost first announcement otherwise costs. Everything else stays at the Fast DDS defaults;
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (set beside it) keeps discovery on this machine.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="seal_monitor_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period>
              <sec>0</sec>
              <nanosec>50000000</nanosec>
            </period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
