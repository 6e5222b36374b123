<?xml version="1.0" encoding="UTF-8"?>
<!-- radio: a slow shared link (hundreds of kbit/s, some loss). Pair with link_profile: radio.
     - MaxMessageSize 1400 B / FragmentSize 1300 B: every datagram fits one radio frame and IP never
       fragments (an IP fragment lost loses the whole datagram); a compact scan fits one datagram.
     - Multicast only for participant discovery (SPDP): data goes unicast, so a robot's radio never
       carries samples meant for others (poses travel in per-robot partitions).
     - Peers: set TSDSLAM_PEER to the base station's address so discovery works where multicast
       does not cross the radio.
     - MaxRexmit bounds a retransmit burst so repairs never flood the radio queue.
     - SPDPInterval 5s (Cyclone's default is 30 s): a participant whose first announcement the
       link lost is found 5 s later, not 30 s (the robot's map subscriber, a participant of its
       own, got no tiles in 3 of 13 jammed-link runs before).
     - MaxAutoParticipantIndex 9 (the loopback profile has 40): unicast SPDP goes to one port per
       participant index on each peer, so every announcement is a burst of 10 datagrams per
       participant, not 41. With 41, the robot's two participants sent about 27 kB at once; the
       link's queue (300 ms at 256 kbit/s, under 10 kB) dropped two thirds of it, and with it,
       now and then, the announcement that mattered (the robot's map subscriber got no tiles in 4
       of 49 jammed-link runs; once the robot found no server within 30 s). Raise it if more than
       10 DDS processes run on the base station.
     Pick it for links from about 128 kbit/s to a few Mbit/s with up to ~10 % loss. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface autodetermine="true" priority="default"/></Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
      <MaxMessageSize>1400B</MaxMessageSize>
      <FragmentSize>1300B</FragmentSize>
    </General>
    <Discovery>
      <Tag>${TSDSLAM_DDS_TAG:-tsdslam}</Tag>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>9</MaxAutoParticipantIndex>
      <SPDPInterval>5s</SPDPInterval>
      <Peers><Peer Address="${TSDSLAM_PEER:-127.0.0.1}"/></Peers>
    </Discovery>
    <Internal>
      <BurstSize><MaxRexmit>8kB</MaxRexmit></BurstSize>
    </Internal>
  </Domain>
</CycloneDDS>
