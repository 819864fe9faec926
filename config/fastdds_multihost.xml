<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS 2.14 profile for sea_control split over hosts (docs/deployment.md).

  - Same-host traffic (the driver and the torque controller on the real-time PC)
    goes over shared memory, as with the localhost profile. Fast DDS uses a shared-memory
    locator only between participants with the same host id (a hash of the host's IPv4
    addresses), so nothing crosses hosts through it.
  - Traffic between hosts goes over UDPv4 bound to one interface only: the address in
    ${SEA_DDS_INTERFACE} (this host's address on the control network, e.g. 192.168.10.2).
    Builtin transports are off, so no other interface is used. (Whitelisting 127.0.0.1
    beside it made the torque loop stall 20-90 ms once a second on the same host, at
    each participant announcement: measured, docs/deployment.md.)
  - Discovery is multicast (239.255.0.1) on that interface. On a network without
    multicast, list the other hosts in ROS_STATIC_PEERS (semicolon-separated); both need
    ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (with LOCALHOST, rmw_fastrtps replaces these
    transports with its own localhost-only ones). scripts/run_suite.sh, given this
    profile, sets the range and refuses to start without SEA_DDS_INTERFACE.
  - A participant not heard from for 3 s (a dead node, or a partition longer than that)
    is dropped; it is rediscovered by the 1 s announcements once the link is back.

  Load it with FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.14 reads ${NAME} in element
  texts from the environment).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>sea_shm</transport_id>
      <type>SHM</type>
      <default_reception_threads>
        <scheduling_policy>1</scheduling_policy>  <!-- SCHED_FIFO, as in fastdds_localhost.xml -->
        <priority>45</priority>
      </default_reception_threads>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>sea_udp_control_network</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>${SEA_DDS_INTERFACE}</address>
      </interfaceWhiteList>
      <default_reception_threads>
        <scheduling_policy>1</scheduling_policy>
        <priority>45</priority>
      </default_reception_threads>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="sea_multihost" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>3</sec></leaseDuration>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports>
        <transport_id>sea_shm</transport_id>
        <transport_id>sea_udp_control_network</transport_id>
      </userTransports>
    </rtps>
  </participant>
</profiles>
