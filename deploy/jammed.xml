<?xml version="1.0" encoding="UTF-8"?>
<!-- jammed: a link that is slow (tens of kbit/s), lossy (10-30 %) or intermittently jammed.
     Pair with link_profile: jammed (best-effort poses and status; only map tiles, announces and
     commands are reliable). As radio.xml, plus:
     - no multicast at all: discovery by unicast to TSDSLAM_PEER only;
     - a smaller retransmit burst, so repairs of map tiles never starve scans and poses;
     - slower participant announcements (SPDPInterval), cutting discovery chatter;
     - MaxAutoParticipantIndex 9, as in radio.xml: each announcement is 10 datagrams per
       participant and peer, not 41 (raise it for more than 10 DDS processes on one host).
     Pick it below ~128 kbit/s or above ~10 % frame loss. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface autodetermine="true" priority="default"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>1400B</MaxMessageSize>
      <FragmentSize>1300B</FragmentSize>
    </General>
    <Discovery>
      <Tag>${TSDSLAM_DDS_TAG:-tsdslam}</Tag>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>9</MaxAutoParticipantIndex>
      <Peers><Peer Address="${TSDSLAM_PEER:-127.0.0.1}"/></Peers>
      <SPDPInterval>10s</SPDPInterval>
    </Discovery>
    <Internal>
      <BurstSize><MaxRexmit>3kB</MaxRexmit></BurstSize>
    </Internal>
  </Domain>
</CycloneDDS>
