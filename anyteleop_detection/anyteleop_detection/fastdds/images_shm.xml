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
  The data_writer / data_reader profiles are what rmw_fastrtps_cpp sets itself
  (asynchronous publishing, payloads preallocated with realloc, no data
  sharing), except that readers free a sample's payload when it is taken
  (DYNAMIC): a reader that once received a huge image does not keep its
  payload. They take effect only with RMW_FASTRTPS_USE_QOS_FROM_XML=1, which
  configure_fastdds(free_large_samples=True) sets (the hand detector).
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
  <data_writer profile_name="anyteleop_writer" is_default_profile="true">
    <qos>
      <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      <data_sharing><kind>OFF</kind></data_sharing>
    </qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
  </data_writer>
  <data_reader profile_name="anyteleop_reader" is_default_profile="true">
    <qos>
      <data_sharing><kind>OFF</kind></data_sharing>
    </qos>
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
  </data_reader>
</profiles>
