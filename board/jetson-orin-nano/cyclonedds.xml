<?xml version="1.0" encoding="utf-8"?>
<!-- Cyclone DDS 0.10 profile of the jetson-orin-nano board: the clinic network on eth0 (change the
     interface name to the box's), multicast discovery, a 1 s participant lease so that a
     navigation system notices a dead box within 1 s. See comms/README.md. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0" multicast="true"/>
      </Interfaces>
      <AllowMulticast>true</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <LeaseDuration>1s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
