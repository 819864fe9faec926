<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS 2.14 profile for sea_control: traffic stays on this machine.
  Shared memory carries same-host data; a UDPv4 transport limited to 127.0.0.1
  carries discovery. Builtin transports are off, so the listening sockets bind
  127.0.0.1 only. Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps adds
  a UDPv4 transport of its own, whose output sockets bind 0.0.0.0 and each
  interface's address; they send to 127.0.0.1 only (test/nodes/test_localhost_traffic.py
  counts every packet). Load it with FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.14 ignores
  the newer FASTDDS_DEFAULT_PROFILES_FILE name).

  The shared-memory reception threads (which hand joint_states and motor_command
  to the executors) run under SCHED_FIFO 45, below the driver's loop (50) and the
  controller's executor (46: its publish is not preempted by the reader thread it
  wakes), above the impedance executor (40): left at normal priority they waited
  behind the FIFO node threads on a 2-core machine. Without CAP_SYS_NICE or an rtprio limit,
  Fast DDS prints "Problem to set scheduler of thread ... Operation not permitted"
  once per reception thread and runs them with normal scheduling; data still flows.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>sea_shm</transport_id>
      <type>SHM</type>
      <default_reception_threads>
        <scheduling_policy>1</scheduling_policy>  <!-- SCHED_FIFO -->
        <priority>45</priority>
      </default_reception_threads>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>sea_udp_localhost</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="sea_localhost" is_default_profile="true">
    <rtps>
      <!-- A participant that dies (SIGKILL) is dropped after 3 s instead of Fast DDS's 20 s:
           until then a restarted node's shared-memory port could still be the dead one's for the
           writers that served it, and the driver still counted the dead controller's publisher. -->
      <builtin>
        <discovery_config>
          <leaseDuration><sec>3</sec></leaseDuration>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports>
        <transport_id>sea_shm</transport_id>
        <transport_id>sea_udp_localhost</transport_id>
      </userTransports>
    </rtps>
  </participant>
</profiles>
