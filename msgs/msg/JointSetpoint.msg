# Desired state of the actuated joints: the screw angles theta_i = 2*pi*d_i/p of
# the three lead screws (p: screw lead, d_i: nut travel along rail i).
# Published by cpr-ik on /cpr/joint_setpoint, consumed by cpr-controller.
# All arrays have the same length and the order of name.

# header.stamp: the time this setpoint is for.
std_msgs/Header header

# Joint names: "screw_1", "screw_2", "screw_3".
string[] name

# Desired screw angle theta_d (rad).
float64[] position

# Desired screw angular velocity (rad/s).
float64[] velocity

# Desired screw angular acceleration (rad/s^2).
float64[] acceleration
