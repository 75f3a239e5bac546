# The stack on the real DCT0040 over RS485 (`cpr-launch launch-scripts/hardware.yaml`):
# the prototype robot of Li & Xu (Tables I and II) and the settings of the bridge.
# SI units: metres, radians, seconds, newton-metres.
/**:
  ros__parameters:
    geometry:
      base_radius: 0.150
      platform_radius: 0.020
      leg_length: 0.180
      rail_angle: 0.7853981633974483      # 45 deg
      twist_angle: 0.0
      half_stroke: 0.050
      ujoint_limit: 0.3839724354387525    # 22 deg
    dynamics:
      platform_mass: 0.4
      nut_mass: 0.4
      leg_mass: 0.2
      screw_lead: 0.003
      screw_pitch_diameter: 0.015
      screw_friction_coefficient: 0.1
      gravity: 9.80665

/cpr/cpr_dct0040_bridge:
  ros__parameters:
    port: /dev/ttyUSB0          # the USB-RS485 adapter (set its FTDI latency timer to 1 ms)
    baud_rate: 1000000          # 1 kHz needs >= ~820 kbaud 8N1 (measured); 921600 is the lowest standard rate with margin
    parity: none                # none | even | odd
    timeout: 0.002              # reply timeout after the request is written (s)
    rs485_address: 1
    turnaround: 0.0             # extra half-duplex wait before reading (s)
    rate_hz: 1000.0
    counts_per_revolution: 16384
    command_timeout_cycles: 3   # older effort commands -> zero torque + ERROR diagnostic (INFO if the last was zero torque)
    torque_limit: 0.5           # per axis (N m); changeable at run time
    auto_enable: true
    drive_watchdog: 0.005       # drive-side: no SetTorques for 5 ms -> zero torque, disabled
    reconnect_min: 0.1          # backoff when the port vanishes (s)
    reconnect_max: 2.0
    realtime_priority: 0        # SCHED_FIFO priority of the serial thread (0: off)
    startup_grace: 2.0          # a drive silent after start is INFO 'waiting for the drive' this long, then ERROR (s)

/cpr/cpr_ik:
  ros__parameters:
    min_conditioning_index: 0.05

/cpr/cpr_controller:
  ros__parameters:
    kp: 625.0                   # the paper's gains in free motion; 10000 / 200 in contact (see README)
    kd: 50.0
    torque_limit: 0.5
    load_compensation: true
    observer_bandwidth: 150.0
    load_feedforward: true            # the chest identified on line, predicted at the setpoint
    load_feedforward_lead_cycles: 1.0
    chest_model_forgetting: 0.999

/cpr/cpr_trajectory:
  ros__parameters:
    mode: idle                  # clinicians start compressions by the services
    rate_per_min: 102.0
    depth: 0.053
    ventilation_pause: 3.0
    # The chest probe before the first stroke (18 mm at 30 mm/s) judges the set depth
    # against these limits: keep them the supervisor's max_force and the controller's
    # torque_limit.
    chest_probe_depth: 0.018
    max_force: 1000.0
    torque_limit: 0.5

/cpr/cpr_supervisor:
  ros__parameters:
    # The bridge's (3 cycles) and the drive's (5 ms) watchdogs zero the torque first; these
    # are the node-gone backstop.
    joint_states_timeout: 0.2       # s without a message → e-stop (bridge or link gone)
    controller_state_timeout: 0.2   # controller gone
    platform_position_timeout: 0.2  # IK gone
    status_timeout: 1.0             # trajectory gone (status comes at 10 Hz)
    max_force: 1000.0               # N, force estimate from the motor torques (Jᵀ); Tsitlik's chest: ~720 N at 60 mm
    force_hold: 0.02
    max_depth: 0.060                # guideline maximum below the start position (m)
    depth_margin: 0.005
    max_tracking_error: 0.005       # m, platform space
    tracking_error_hold: 0.05
    trip_on_diagnostics: true
    diagnostic_error_hold: 3.0      # a node's ERROR (not the e-stop's) for 3 s trips
