"""ROS 2 launch file for the real DCT0040 (RS485 adapter on /dev/ttyUSB0), for sites that use
`ros2 launch`; the same set as launch-scripts/hardware.yaml.

    ros2 launch launch-scripts/cpr_hardware.launch.py bin_dir:=/opt/cpr/bin params:=/opt/cpr/params/hardware.yaml [record:=/data/bag]
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, Shutdown
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression


def generate_launch_description():
    bin_dir = LaunchConfiguration("bin_dir")
    record = LaunchConfiguration("record")
    params = LaunchConfiguration("params")
    port = LaunchConfiguration("port")

    controller = LaunchConfiguration("controller")
    # cpr-controller runs as its own process only in the separate form.
    separate = IfCondition(PythonExpression(["'", controller, "' == 'separate'"]))

    def node(executable, *args, condition=None):
        # Critical to the loop: when it exits, the whole launch shuts down (as cpr-launch
        # stops the set; every node stops in its own safe way on SIGINT).
        return ExecuteProcess(cmd=[PathJoinSubstitution([bin_dir, executable]), *args],
                              output="screen", name=executable,
                              on_exit=Shutdown(reason=f"{executable} exited"), condition=condition)

    def observer(executable, *args):
        # Not critical to the loop (it only observes): respawned when it exits, as
        # `critical: false` in cpr-launch's files.
        return ExecuteProcess(cmd=[PathJoinSubstitution([bin_dir, executable]), *args],
                              output="screen", name=executable, respawn=True, respawn_delay=1.0)

    ros_args = ["--ros-args", "--params-file", params]
    return LaunchDescription([
        DeclareLaunchArgument("bin_dir", default_value=os.path.join(os.getcwd(), "target", "release")),
        DeclareLaunchArgument("params", default_value=os.path.join(os.getcwd(), "params", "hardware.yaml")),
        DeclareLaunchArgument("port", default_value="/dev/ttyUSB0"),
        DeclareLaunchArgument("controller", default_value="separate",
                              description="separate (cpr-controller process) | composed (in the bridge's serial thread)"),
        DeclareLaunchArgument("record", default_value="",
                              description="bag directory for cpr-recorder; empty: no recording"),
        # The recorder when record:=DIR is given, started first. Not critical to the loop:
        # respawned if it dies, continuing the same bag (append) while CPR goes on.
        ExecuteProcess(
            cmd=[PathJoinSubstitution([bin_dir, "cpr-recorder"]), "--ros-args", "-p", ["output:=", record],
                 "-p", "append:=true"],
            output="screen",
            name="cpr-recorder",
            respawn=True,
            respawn_delay=1.0,
            condition=IfCondition(PythonExpression(["'", record, "' != ''"])),
        ),
        # controller:=composed: the controller in the bridge's serial thread.
        node("cpr-dct0040-bridge", *ros_args, "-p", ["port:=", port], "-p", ["controller:=", controller],
             "-p", "lock_memory:=true"),
        # URDF, /tf_static and /tf for RViz2 and Foxglove.
        observer("cpr-state-publisher", *ros_args),
        node("cpr-ik", *ros_args),
        node("cpr-controller", *ros_args, condition=separate),
        node("cpr-trajectory", *ros_args, "-p", "mode:=idle"),
        # Safety supervisor: trips the latched /cpr/estop on any limit.
        node("cpr-supervisor", *ros_args),
    ])
