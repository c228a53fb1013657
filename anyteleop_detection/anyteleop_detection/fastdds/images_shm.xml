<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile for processes that publish camera images
  (anyteleop_detection camera_driver / hand_detector). Fast DDS's built-in
  shared-memory transport has 512 KiB segments: a 640x480 rgb8 image (900 KiB)
  does not fit and goes over fragmented UDP (13-16 ms per hop here). A 32 MiB
  segment carries images over shared memory (about 2.5 ms; docs/detection.md).
  UDPv4 stays enabled for discovery and for peers on other hosts.
  Loaded by anyteleop_detection.image_transport.configure_fastdds() unless
  FASTRTPS_DEFAULT_PROFILES_FILE / FASTDDS_DEFAULT_PROFILES_FILE is already set
  or ANYTELEOP_FASTDDS_PROFILE=off.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>anyteleop_shm_large</transport_id>
      <type>SHM</type>
      <segment_size>33554432</segment_size>
      <maxMessageSize>16777216</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>anyteleop_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="anyteleop_images_shm" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>anyteleop_shm_large</transport_id>
        <transport_id>anyteleop_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
