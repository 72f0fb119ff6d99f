# nasion appliance configuration: a recorded session replayed on this development machine.
# Every key is documented in firmware/README.md ("Configuration"); omitted keys take the defaults
# shown there. Run with: nasion run --config board/loopback/nasion.yaml
board: loopback                 # board/<name>: GPIO line names, thread CPUs, DDS profile

source:
  replay: build/demo-session    # a session directory (master.mkv, subordinate.mkv, rig.json)
  fast: false                   # true: as fast as possible instead of the recorded timing
  duration_s: 0                 # stop after this much recorded time (0: all of it)

calibration:
  rig: ""                       # rig.json (ref_T_sub); empty: <replay>/rig.json

phm: ""                         # the personalized head model; empty: <replay>/subject.phm

tracker:
  method: fused                 # fused (the box) | stereo | stereo-phm | mono | mono-phm | depth-phm | marle
  landmarks: eyes-nose-brows-mouth  # eyes-nose | eyes-nose-brows | eyes-nose-brows-mouth | all
  face_detector: blazeface      # blazeface (then dlib HOG if it finds nothing) | hog
  iterations: 8                 # Gauss-Newton iterations per frame
  filter:                       # constant-velocity Kalman smoothing of the published pose
    enabled: false
    accel_mm_s2: 100            # white-noise acceleration density: smoothing vs lag
    accel_deg_s2: 50
  gates:                        # a pose failing any gate is published as not valid
    max_reproj_rms_px: 5.0
    max_icp_rms_mm: 3.5
    min_inlier_ratio: 0.4
    max_sigma_mm: 5.0
    max_jump_mm: 40.0
    max_jump_deg: 25.0

state:
  max_coast_s: 0.3              # COASTING (the tracker predicts) at most this long after the last valid pose, then LOST

dds:
  domain: 0
  profile: ""                   # Cyclone DDS XML; empty: board/<board>/cyclonedds.xml
  security:
    enabled: false              # true: DDS Security (toolchain/make-dds-security.sh DIR)
    dir: ""
    identity: ""                # empty: box
  allow_unauthenticated_commands: false  # security off: refuse nasion/command (count it)

gpio:
  backend: sim                  # sim (the replay's TMS_TRIGGER track drives the trigger) | libgpiod | none
  trigger:
    edge: rising                # rising | falling | both
    debounce_us: 200
  interlock:
    target_check: on-tracking   # operator (clinical) | on-tracking (replays, demos)
    max_motion_mm: 3.0          # at the target point, since the target check
    max_motion_deg: 2.0
    target_in_head_mm: [0, 0, 0]
  pulse_log: ""                 # the pulse log (EDGE at once, POSE when known); {session} -> session.id
  confirm:
    line: ""                    # the operator's confirm input; empty: the board's (CONFIRM, simulated)

session:
  id: ""                        # the pulse log's session; empty: the start time (UTC)

output:
  poses_csv: ""                 # every published pose, Pose CSV format
  live_view: true               # the one-line terminal view

watchdog:
  stall_s: 2.0                  # a stage silent this long: FAULT, interlock low, exit 3
