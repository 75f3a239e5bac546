# Prototype of Li & Xu (Tables I and II), SI units: metres, radians, kilograms.
/**:
  ros__parameters:
    geometry:
      base_radius: 0.150          # a
      platform_radius: 0.020      # b
      leg_length: 0.180           # l
      rail_angle: 0.7853981633974483      # alpha = 45 deg
      twist_angle: 0.0            # theta (must be 0 for the translational design)
      half_stroke: 0.050          # S: prismatic limit |d_i| <= S
      ujoint_limit: 0.3839724354387525    # phi = 22 deg
    dynamics:
      platform_mass: 0.4          # m_p
      nut_mass: 0.4               # m_s
      leg_mass: 0.2               # m_l
      screw_lead: 0.003           # p
      screw_pitch_diameter: 0.015 # d_s
      screw_friction_coefficient: 0.1     # mu_c
      gravity: 9.80665
