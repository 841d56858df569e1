<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration template for a havtune site: the gateways (one havd per rig or
     crew) and the fleet hosts (havfleet, dashboards) find each other by unicast only, on one
     named interface; no multicast is sent or joined.

     To use it on a host:
       1. copy it to /etc/havtune/dds.xml;
       2. set the interface: HAV_DDS_IFACE in the units' environment (a drop-in with
          Environment=HAV_DDS_IFACE=enp2s0), or write the name in place of the default below;
       3. list every host of the site as a Peer, this one included (the same list on every
          host): a new gateway is one more Peer line on every host, then a restart of their
          services (systemctl restart havd havfleet);
       4. point the services at it: Environment=CYCLONEDDS_URI=file:///etc/havtune/dds.xml;
       5. give the site a tag of its own (HAV_DDS_TAG, e.g. the site's name) so that a second
          site or a test rig on the same network never matches this one.
     MaxAutoParticipantIndex bounds the ports a host probes per peer (participants per host:
     havd, havfleet, havctl, havtop, havweb ... ; 20 leaves room for tools run by hand).
     With DDS Security (docs/security.md) havpki writes the Security section into a copy of
     this file. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${HAV_DDS_IFACE:-eth0}" multicast="false"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <!-- every host of the site: gateways and fleet hosts (examples; replace) -->
        <Peer Address="192.0.2.11"/>  <!-- gateway rig-1 -->
        <Peer Address="192.0.2.12"/>  <!-- gateway rig-2 -->
        <Peer Address="192.0.2.20"/>  <!-- fleet host: havfleet, dashboards -->
      </Peers>
      <Tag>${HAV_DDS_TAG:-havtune-site}</Tag>
    </Discovery>
  </Domain>
</CycloneDDS>
