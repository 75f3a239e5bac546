# Internal state of the computed-torque joint controller, one entry per joint in
# the order of the JointSetpoint / JointState names ("screw_1", "screw_2", "screw_3").
# Published by cpr-controller on /cpr/controller_state.

# header.stamp: the time of the control cycle that produced these values.
std_msgs/Header header

# Position tracking error theta_d - theta (rad).
float64[] position_error

# Velocity tracking error (rad/s).
float64[] velocity_error

# Feed-forward (model) part of the joint torque (N m).
float64[] feedforward_effort

# Feedback (PD) part of the joint torque (N m).
float64[] feedback_effort

# Torque sent on /cpr/effort_command, after limiting (N m).
float64[] commanded_effort

# True where the commanded torque was clipped to the joint's torque limit.
bool[] saturated

# True while the controller is faulted and commands zero torque.
bool fault

# Human-readable cause of the fault, empty when fault is false.
string fault_reason

# Age of the joint measurement used in this cycle (s).
float64 measurement_age

# Estimated load torque at each screw that the model does not explain (N m): what the
# disturbance observer sees, e.g. the chest pushing back.
float64[] disturbance_effort

# Estimated external force on the platform from the environment (N, frame cpr_base,
# +z pushes the platform up), from the load torques through the model (J^T).
geometry_msgs/Vector3 external_force
