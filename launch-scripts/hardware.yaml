# The real DCT0040 on /dev/ttyUSB0 (RS485 adapter). `cpr-launch launch-scripts/hardware.yaml`
# Variables: ${launch_dir} (this file's folder), ${run_dir}.
nodes:
  - name: bridge
    executable: cpr-dct0040-bridge
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml", -p, "port:=/dev/ttyUSB0"]
    ready: {log: " up", timeout: 15}
  - name: ik
    executable: cpr-ik
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml"]
    ready: {log: " up", timeout: 15}
  - name: controller
    executable: cpr-controller
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml"]
    ready: {log: " up", timeout: 15}
  - name: trajectory
    executable: cpr-trajectory
    args: [--ros-args, --params-file, "${launch_dir}/../params/hardware.yaml", -p, "mode:=idle"]
    ready: {log: " up", timeout: 15}
stop_order: [trajectory, controller, ik, bridge]
