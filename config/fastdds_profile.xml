<?xml version="1.0" encoding="UTF-8" ?>
<!-- Optional Fast DDS default participant profile (docs/reliability.md): a participant that
     stops announcing itself (a SIGKILLed node) is dropped after 2 s instead of Fast DDS's default
     20 s, so the graph notices a lost node quickly. Opt in with
     FASTRTPS_DEFAULT_PROFILES_FILE=<this file> for every process of the graph; not the default. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ftc_arm_default" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
