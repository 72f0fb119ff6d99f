<?xml version="1.0" encoding="utf-8"?>
<!-- Cyclone DDS 0.10 profile for tests and the demo: loopback only, nothing leaves the machine.
     On `lo` the NetworkInterface needs multicast="true" in 0.10 for SPDP discovery to work.
     The participant lease of 1 s lets a consumer notice a dead box (a killed process) within
     1 s; writers also use a 0.5 s automatic-liveliness lease (comms/README.md). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" multicast="true"/>
      </Interfaces>
      <AllowMulticast>true</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <LeaseDuration>1s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
