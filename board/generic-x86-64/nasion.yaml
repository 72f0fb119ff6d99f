# nasion appliance configuration for the generic-x86-64 board: two live Azure Kinects (master, subordinate)
# and the board's GPIO lines. Keys: firmware/README.md ("Configuration").
board: generic-x86-64

source:
  master_serial: "000000000000"       # the Kinect wired as sync master (left, S_ref); see 'nasion inspect'
  subordinate_serial: "000000000001"  # the subordinate (right); its Sync In from the master's Sync Out

calibration:
  rig: /var/lib/nasion/rig.json       # ref_T_sub from the rig calibration

phm: /var/lib/nasion/subject.phm      # this patient's head model

dds:
  domain: 0                           # profile: $CYCLONEDDS_URI (the unit: /etc/nasion/cyclonedds.xml)
  security:                           # DDS Security: the clinical default (comms/README.md)
    enabled: true                     # only participants the CA signed; encrypted topics
    dir: /etc/nasion/dds-security     # toolchain/make-dds-security.sh /etc/nasion/dds-security
    identity: box                     # box.pem / box.key: the only publisher of the box's topics
  allow_unauthenticated_commands: false  # commands only from permitted participants

gpio:
  backend: libgpiod                   # lines by name from board/generic-x86-64/Board.hpp
  trigger:
    edge: rising
    debounce_us: 200
  interlock:
    target_check: operator            # high only after the operator confirms the coil on target
    max_motion_mm: 3.0
    max_motion_deg: 2.0
  pulse_log: /var/lib/nasion/pulses-{session}.csv  # kept on removal (a clinical record)

output:
  live_view: false                    # under systemd

watchdog:
  stall_s: 2.0
