<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS (rmw_fastrtps_cpp) transports for 64 x 1024 LiDAR clouds (1 MB a sample):
     shared memory segments of 16 MB instead of 0.5 MB, and 4 MB UDP socket buffers, so a
     full sweep neither falls back to fragmented UDP nor overflows a 208 KB socket buffer
     while the receiver is busy (best-effort clouds were then lost whole).
     Used by the estimator (importance_node.ros.main) and the lab's DDS tools when
     FASTRTPS_DEFAULT_PROFILES_FILE is unset; set that variable to use your own. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_large</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
      <maxMessageSize>4194304</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp_large</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="large_samples" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm_large</transport_id>
        <transport_id>udp_large</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
