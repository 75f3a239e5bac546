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
    baud_rate: 1000000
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

/cpr/cpr_ik:
  ros__parameters:
    min_conditioning_index: 0.05
