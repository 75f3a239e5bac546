# The whole stack on the simulated DCT0040; `cpr-launch sim` runs this file.
# Variables: ${run_dir} (a fresh directory of this run), ${params} (the parameter file),
# ${trajectory_mode}, ${auto_start}, ${kp}, ${kd}, ${chest_height} (from --mode: -0.128, or
# off for the paper's free-motion trajectory), ${mode}, ${controller} (`--controller`:
# separate, the default, or composed) and ${controller_process} (true for separate, empty for
# composed).
# ${record}: the bag directory of `--record DIR` (empty without it).
# ${speed} (simulated seconds per wall second) and ${use_sim_time} (true: the simulator
# publishes /clock, every node follows it; `--speed X`, `--use-sim-time`).
nodes:
  # The recorder, only with `--record DIR`: started first, so the bag holds the whole run;
  # not in stop_order, so it stops last (the orderly stop is recorded too). Not critical to
  # the loop: if it dies, CPR goes on and it is restarted with backoff; `append` makes the
  # new one recover what the dead one left and continue the same bag as a new split.
  - name: recorder
    executable: cpr-recorder
    enabled: "${record}"
    critical: false
    args: [--ros-args, -p, "output:=${record}", -p, "append:=true", -p, "foxglove_port:=${foxglove_port}", -p, "use_sim_time:=${use_sim_time}"]
    ready: {log: " up", timeout: 15}
    stop_timeout: 10
  # --baud: as the bridge's baud_rate in params/sim.yaml (2 Mbaud, see there).
  - name: dct0040-sim
    executable: dct0040-sim
    args: [--link, "${run_dir}/dct0040", --baud, "2000000", --params, "${params}", --chest-height, "${chest_height}", --speed, "${speed}", --clock, "${use_sim_time}"]
    ready: {file: "${run_dir}/dct0040", timeout: 10}
    realtime_priority: 20
  # controller:=composed runs the controller in the bridge's serial thread (no DDS hop on the
  # torque path) and serves /cpr/cpr_controller from this process; its gains then come with
  # the node prefix (unprefixed -p are the bridge's; ignored by the bridge in separate form).
  # A managed node (lifecycle): started unconfigured (managed:=true); once it is up the
  # launcher configures (port, drive watchdog) and activates it (drive enabled) before the
  # next node starts, and deactivates it (zero torque, disabled) before its stop signal.
  - name: bridge
    executable: cpr-dct0040-bridge
    args: [--ros-args, --params-file, "${params}", -p, "port:=${run_dir}/dct0040", -p, "managed:=true", -p, "controller:=${controller}", -p, "cpr_controller:kp:=${kp}", -p, "cpr_controller:kd:=${kd}", -p, "use_sim_time:=${use_sim_time}", -p, "cpr_controller:use_sim_time:=${use_sim_time}"]
    lifecycle: /cpr/cpr_dct0040_bridge
    ready: {log: " up", timeout: 15}
    realtime_priority: 20
  # URDF on /robot_description, /tf_static, and /tf from the joint states (for RViz2,
  # Foxglove, the bag). Not critical to the loop (it only observes): restarted with backoff.
  - name: state-publisher
    executable: cpr-state-publisher
    critical: false
    args: [--ros-args, --params-file, "${params}", -p, "use_sim_time:=${use_sim_time}"]
    ready: {log: " up", timeout: 15}
  - name: ik
    executable: cpr-ik
    args: [--ros-args, --params-file, "${params}", -p, "use_sim_time:=${use_sim_time}"]
    ready: {log: " up", timeout: 15}
    realtime_priority: 10
  # Only in the separate form (composed: inside the bridge).
  - name: controller
    executable: cpr-controller
    enabled: "${controller_process}"
    args: [--ros-args, --params-file, "${params}", -p, "kp:=${kp}", -p, "kd:=${kd}", -p, "use_sim_time:=${use_sim_time}"]
    ready: {log: " up", timeout: 15}
    realtime_priority: 20
  - name: trajectory
    executable: cpr-trajectory
    args: [--ros-args, --params-file, "${params}", -p, "mode:=${trajectory_mode}", -p, "auto_start:=${auto_start}", -p, "use_sim_time:=${use_sim_time}"]
    ready: {log: " up", timeout: 15}
    realtime_priority: 10
  # Safety supervisor: liveness, limits, /diagnostics → latched /cpr/estop.
  - name: supervisor
    executable: cpr-supervisor
    args: [--ros-args, --params-file, "${params}", -p, "use_sim_time:=${use_sim_time}"]
    ready: {log: " up", timeout: 15}
# Every other node is critical to the loop (the default, `critical: true`): if one dies, the
# set is stopped in the safe order below.
# realtime_priority: the loop's processes (serial link, drive, controller) run SCHED_FIFO 20
# so the rest of the set cannot delay a cycle, and the setpoint chain (trajectory, IK) FIFO 10
# so that other work on the host cannot starve it into the controller's extrapolation (a
# warning and the normal scheduler without root or CAP_SYS_NICE).
# Safe order: no new setpoints, then zero torque, then the link, then the robot.
# The supervisor first, so that the orderly stop does not trip the e-stop.
stop_order: [supervisor, trajectory, controller, ik, bridge, dct0040-sim]
