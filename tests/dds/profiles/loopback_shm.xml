<?xml version="1.0" encoding="UTF-8"?>
<!-- Test profile: like server/dds/profiles/loopback.xml (unicast discovery on 127.0.0.1) but
     with the shared-memory transport added, so tests can check that no segments are left
     behind after shutdown and that the bridge falls back to UDP when /dev/shm is short. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>amsim_test_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>amsim_test_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="amsim_test_loopback_shm" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>amsim_test_shm</transport_id>
          <transport_id>amsim_test_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
