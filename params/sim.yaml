# The whole stack on the simulated DCT0040 (`cpr-launch sim`): the prototype robot of
# Li & Xu (Tables I and II), SI units, plus the settings of each node.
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
    # The simulated line runs at 2 Mbaud (launch-scripts/sim.yaml passes the same --baud to
    # dct0040-sim): at 1 Mbaud one cycle's 70 bytes take 720 µs of the 1 ms period, and on a
    # loaded 2-core host over half the cycles then overran (21 300 in 40 s; 1 060 in 60 s at 2 Mbaud).
    baud_rate: 2000000
    rate_hz: 1000.0
    torque_limit: 0.5
    command_timeout_cycles: 10    # 3 (the default, as on hardware) trips on DDS jitter of a loaded 2-core sim host
    drive_watchdog: 0.02       # the 5 ms default trips on a loaded 2-core simulator host

/cpr/cpr_controller:
  ros__parameters:
    joint_state_timeout_cycles: 10.0   # as the bridge's command_timeout_cycles above
    kp: 625.0          # the paper's gains (eq 31)
    kd: 50.0
    torque_limit: 0.5
    load_compensation: true
    observer_bandwidth: 150.0
    load_feedforward: true            # the chest identified on line, predicted at the setpoint
    load_feedforward_lead_cycles: 1.0
    chest_model_forgetting: 0.999

/cpr/cpr_ik:
  ros__parameters:
    min_conditioning_index: 0.05

/cpr/cpr_supervisor:
  ros__parameters:
    # Freshness: 0.2 s on hardware; 0.5 s here, for a loaded 2-core simulator host (gaps of
    # 200 ms in the 1 kHz streams are seen there under load 7). The bridge's and the drive's
    # own watchdogs zero the torque within 10-20 ms anyway; this is the node-gone backstop.
    joint_states_timeout: 0.5       # s without a message → e-stop (bridge or link gone)
    controller_state_timeout: 0.5   # controller gone
    platform_position_timeout: 0.5  # IK gone
    status_timeout: 2.0             # trajectory gone (status comes at 10 Hz)
    max_force: 1000.0               # N, force estimate from the motor torques (Jᵀ)
                                    # (cpr_trajectory's chest probe has its own max_force, 1000 N by default: keep them equal)
    force_hold: 0.05                # hardware 0.02; spikes of late cycles on a loaded host
    max_depth: 0.060                # guideline maximum below the start position (m)
    depth_margin: 0.005
    # Hardware: 5 mm for 50 ms. On a loaded 2-core simulator host late cycles zero the torque
    # for a moment (the screws lock) while the setpoint runs on: errors of 18 mm were seen
    # there for over 0.1 s, peaks of 109 mm for less. Depth and force have their own limits.
    max_tracking_error: 0.020       # m, platform space
    tracking_error_hold: 0.5
    trip_on_diagnostics: true
    diagnostic_error_hold: 10.0     # a node's ERROR (not the e-stop's) for 10 s trips (hardware 3 s):
                                    # a loaded host makes the bridge report stale commands often
