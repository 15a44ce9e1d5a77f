<?xml version="1.0" encoding="UTF-8"?>
<!-- amsim: DDS on the loopback interface only (no multicast, no shared memory), for tests and
     for single-machine use. Use with `amsim serve \-\-dds-profile FILE`, `amsim dds-echo
     \-\-profile FILE`, or FASTRTPS_DEFAULT_PROFILES_FILE=FILE. Participants find each other
     through unicast announcements to 127.0.0.1 (the initial peer), so up to 5 Fast DDS
     participants per domain on this host are discovered (participant ids 0-4). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>amsim_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="amsim_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>amsim_loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <discovery_config>
            <!-- Fast re-announcement: peers that start later are found within 0.25 s. -->
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
