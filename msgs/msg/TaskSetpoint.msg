# Cartesian setpoint of the moving platform of the 3-PUU robot.
# Published by cpr-trajectory on /cpr/task_setpoint, consumed by cpr-ik.
# Frame cpr_base (REP 103, z up, origin O at the centre of the base; the platform
# hangs below the base, so z < 0). SI units.

# header.stamp: the time this setpoint is for. header.frame_id: "cpr_base".
std_msgs/Header header

# Desired position of the platform centre P (m).
geometry_msgs/Point position

# Desired velocity of P (m/s).
geometry_msgs/Vector3 velocity

# Desired acceleration of P (m/s^2).
geometry_msgs/Vector3 acceleration

# Setpoint counter of the publishing trajectory generator, +1 per setpoint.
# (Not named "sequence": that is an IDL keyword, which DDS IDL compilers reject.)
uint32 seq

# Phase of the trajectory generator that produced this setpoint, one of the
# cpr_msgs/CprStatus PHASE_* values (IDLE, ADJUST, ACTIVE, PAUSED, STOPPED).
string phase
