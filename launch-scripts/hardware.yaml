# The real DCT0040 on /dev/ttyUSB0 (RS485 adapter). `cpr-launch launch-scripts/hardware.yaml [--record DIR]`
# Variables: ${launch_dir} (this file's folder), ${run_dir}, ${controller} and
# ${controller_process} (`--controller separate|composed`, default separate: composed runs
# the controller in the bridge's serial thread and does not start cpr-controller).
# ${record}: the bag directory of `--record DIR` (empty without it).
nodes:
  # The recorder, only with `--record DIR`: started first, so the bag holds the whole run;
  # not in stop_order, so it stops last (the orderly stop is recorded too). Not critical to
  # the loop: if it dies, CPR goes on and it is restarted with backoff; `append` makes the
  # new one recover what the dead one left and continue the same bag as a new split.
  - name: recorder
    executable: cpr-recorder
    enabled: "${record}"
    critical: false
    args: [--ros-args, -p, "output:=${record}", -p, "append:=true", -p, "foxglove_port:=${foxglove_port}"]
    ready: {log: " up", timeout: 15}
    stop_timeout: 10
  # A managed node (lifecycle): started unconfigured (managed:=true); once it is up the
  # launcher configures (port, drive watchdog) and activates it (drive enabled) before the
  # next node starts, and deactivates it (zero torque, disabled) before its stop signal.
  - name: bridge
    executable: cpr-dct0040-bridge
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml", -p, "port:=/dev/ttyUSB0", -p, "managed:=true", -p, "controller:=${controller}", -p, "lock_memory:=true"]
    lifecycle: /cpr/cpr_dct0040_bridge
    ready: {log: " up", timeout: 15}
    realtime_priority: 20
  # URDF on /robot_description, /tf_static, and /tf from the joint states (for RViz2,
  # Foxglove, the bag). Not critical to the loop (it only observes): restarted with backoff.
  - name: state-publisher
    executable: cpr-state-publisher
    critical: false
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml"]
    ready: {log: " up", timeout: 15}
  - name: ik
    executable: cpr-ik
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml"]
    ready: {log: " up", timeout: 15}
    realtime_priority: 10
  # Only in the separate form (composed: inside the bridge).
  - name: controller
    executable: cpr-controller
    enabled: "${controller_process}"
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml"]
    ready: {log: " up", timeout: 15}
    realtime_priority: 20
  - name: trajectory
    executable: cpr-trajectory
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml", -p, "mode:=idle"]
    ready: {log: " up", timeout: 15}
    realtime_priority: 10
  # Safety supervisor: liveness, limits, /diagnostics → latched /cpr/estop.
  - name: supervisor
    executable: cpr-supervisor
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml"]
    ready: {log: " up", timeout: 15}
# Every other node is critical to the loop (the default, `critical: true`): if one dies, the
# set is stopped in the safe order below.
# realtime_priority: the loop's processes run SCHED_FIFO: serial link and controller 20, the
# setpoint chain (trajectory, IK) 10 (a warning without CAP_SYS_NICE).
# The supervisor first, so that the orderly stop does not trip the e-stop.
stop_order: [supervisor, trajectory, controller, ik, bridge]
