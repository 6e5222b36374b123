<?xml version="1.0" encoding="UTF-8"?>
<!-- Loopback only: what every test and script uses (CYCLONEDDS_URI=file://.../deploy/loopback.xml).
     lo has no multicast, so discovery is unicast to 127.0.0.1 over participant indices
     0..MaxAutoParticipantIndex. TSDSLAM_DDS_TAG isolates parallel test runs. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface name="lo"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <Tag>${TSDSLAM_DDS_TAG:-tsdslam}</Tag>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
      <Peers><Peer Address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
