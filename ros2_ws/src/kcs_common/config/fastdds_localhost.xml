<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of the KCS graph (FASTRTPS_DEFAULT_PROFILES_FILE; set by env.sh
  and by kcs_experiments.processes for every node it starts).

  Why: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps (Jazzy) clears the multicast
  discovery locators, replaces the built-in transports by shared memory plus a UDPv4 transport
  with maxInitialPeersRange = 32, and makes 127.0.0.1 the only initial peer. A participant then
  announces itself (SPDP) only to the discovery ports of participant slots 0..31 of its domain
  on this host, and to the participants that announced themselves to it. Slots are taken per
  domain, lowest free first; two participants that both hold a slot of 32 or more never meet,
  silently (measured: with 31 other participants in the domain, a recorder at slot 32 and a
  replay at slot 33 stayed unmatched; see docs/architecture.md, "DDS discovery").

  What: one more UDPv4 transport whose initial peers cover every slot a domain can have
  (ports 7400 + 250 d + 10 + 2 slot stay below the next domain for slot < 120). rmw_fastrtps
  keeps the transports of this profile and adds its own; discovery still goes to 127.0.0.1
  only (no multicast locator), so the graph stays on this machine.

  Services: a service answers through a response writer that must first have matched the
  client's response reader; rmw_fastrtps (8.4, Jazzy) waits for that match at most the
  response writer's reliability max_blocking_time, 100 ms by default, and otherwise drops the
  response ("failed to send response ... (timeout): client will not receive response"; the
  service-discovery race of ros2/ros2#1253; the wait reads the profile named "service" since
  ros2/rmw_fastrtps#704). On a loaded 2-core machine two participants discover each other's
  endpoints up to about 2.3 s apart, so a client that had already found the service waited for
  ever (the path node's reset, the recorder's ~/status in test_recorder). The wait ends as soon
  as the reader matches; 5 s covers the slowest discovery measured here with a margin.
  Writers: a reliable writer's readers acknowledge what they received when the writer sends a
  heartbeat, every 3 s by default, so the last messages were acknowledged only up to 3 s after
  they were sent (measured between two processes: 2.7 to 3.0 s). A node that ends waits for
  those acknowledgements (the simulator at a Ctrl-C, 2 s at most; at at_path_end=stop; the
  replay at its end), since a message not yet acknowledged when its writer goes cannot be
  repaired. The default data_writer sends a heartbeat every 100 ms while something is not
  acknowledged (measured: 0.10 s); nothing more is sent when all is.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>kcs_udp_all_slots</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>120</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="kcs_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>kcs_udp_all_slots</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="kcs_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
  <publisher profile_name="service">
    <qos>
      <reliability>
        <max_blocking_time>
          <sec>5</sec>
          <nanosec>0</nanosec>
        </max_blocking_time>
      </reliability>
    </qos>
  </publisher>
</profiles>
