<?xml version="1.0" encoding="UTF-8"?>
<!-- lan: wired or good Wi-Fi. Cyclone's automatic interface choice and multicast discovery; the
     defaults of message and fragment size (no radio limits). Pair with link_profile: lan.
     Pick it when every robot has a few Mbit/s and little loss. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface autodetermine="true" priority="default"/></Interfaces>
      <AllowMulticast>true</AllowMulticast>
    </General>
    <Discovery>
      <Tag>${TSDSLAM_DDS_TAG:-tsdslam}</Tag>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
    </Discovery>
  </Domain>
</CycloneDDS>
