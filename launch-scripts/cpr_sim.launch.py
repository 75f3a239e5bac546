"""ROS 2 launch file for sites that use `ros2 launch`: the whole stack on the simulated DCT0040,
the same binaries and --ros-args as `cpr-launch sim` (launch-scripts/sim.yaml).

    ros2 launch launch-scripts/cpr_sim.launch.py bin_dir:=$PWD/target/release params:=$PWD/params/sim.yaml mode:=continuous [record:=$PWD/bag] [chest_height:=off] [speed:=0.5] [use_sim_time:=true]

speed:=X runs the simulator X simulated seconds per wall second; X other than 1, or
use_sim_time:=true, makes the simulator publish /clock and every node follow it
(use_sim_time:=true), as `cpr-launch sim --speed X` / `--use-sim-time`.

The Rust binaries are not ament packages, so they are started with ExecuteProcess from
`bin_dir`. The simulator's link is /tmp/cpr_dct0040 unless `link:=` says otherwise.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, Shutdown, TimerAction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression


def generate_launch_description():
    bin_dir = LaunchConfiguration("bin_dir")
    record = LaunchConfiguration("record")
    params = LaunchConfiguration("params")
    mode = LaunchConfiguration("mode")
    link = LaunchConfiguration("link")
    kp = LaunchConfiguration("kp")
    kd = LaunchConfiguration("kd")
    chest_height = LaunchConfiguration("chest_height")
    speed = LaunchConfiguration("speed")
    # Sim time when asked, or implied by a speed other than 1 (cpr-launch's rule).
    sim_time = PythonExpression([
        "'true' if '", LaunchConfiguration("use_sim_time"), "'.lower() == 'true' or float('",
        speed, "') != 1.0 else 'false'"])

    controller = LaunchConfiguration("controller")
    # cpr-controller runs as its own process only in the separate form.
    separate = IfCondition(PythonExpression(["'", controller, "' == 'separate'"]))

    def node(executable, *args, condition=None):
        # Critical to the loop: when it exits, the whole launch shuts down (as cpr-launch
        # stops the set; every node stops in its own safe way on SIGINT).
        return ExecuteProcess(
            cmd=[PathJoinSubstitution([bin_dir, executable]), *args],
            output="screen",
            name=executable,
            on_exit=Shutdown(reason=f"{executable} exited"),
            condition=condition,
        )

    def observer(executable, *args):
        # Not critical to the loop (it only observes): respawned when it exits, as
        # `critical: false` in cpr-launch's files.
        return ExecuteProcess(
            cmd=[PathJoinSubstitution([bin_dir, executable]), *args],
            output="screen",
            name=executable,
            respawn=True,
            respawn_delay=1.0,
        )

    ros_args = ["--ros-args", "--params-file", params, "-p", ["use_sim_time:=", sim_time]]
    return LaunchDescription([
        DeclareLaunchArgument("bin_dir", default_value=os.path.join(os.getcwd(), "target", "release")),
        DeclareLaunchArgument("params", default_value=os.path.join(os.getcwd(), "params", "sim.yaml")),
        DeclareLaunchArgument("mode", default_value="continuous",
                              description="continuous | 30:2 | 15:2 | paper-trajectory | idle"),
        DeclareLaunchArgument("link", default_value="/tmp/cpr_dct0040"),
        DeclareLaunchArgument("kp", default_value="10000.0", description="625.0 for the paper's gains"),
        DeclareLaunchArgument("kd", default_value="200.0", description="50.0 for the paper's gains"),
        DeclareLaunchArgument("chest_height", default_value="-0.128",
                              description="simulated chest (m, cpr_base); off for paper-trajectory, as cpr-launch"),
        DeclareLaunchArgument("controller", default_value="separate",
                              description="separate (cpr-controller process) | composed (in the bridge's serial thread)"),
        DeclareLaunchArgument("speed", default_value="1.0",
                              description="simulated seconds per wall second (other than 1: sim time)"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="true: the simulator publishes /clock and every node follows it"),
        DeclareLaunchArgument("record", default_value="",
                              description="bag directory for cpr-recorder; empty: no recording"),
        # The recorder when record:=DIR is given, started first. Not critical to the loop:
        # respawned if it dies, continuing the same bag (append) while CPR goes on.
        ExecuteProcess(
            cmd=[PathJoinSubstitution([bin_dir, "cpr-recorder"]), "--ros-args", "-p", ["output:=", record],
                 "-p", "append:=true", "-p", ["use_sim_time:=", sim_time]],
            output="screen",
            name="cpr-recorder",
            respawn=True,
            respawn_delay=1.0,
            condition=IfCondition(PythonExpression(["'", record, "' != ''"])),
        ),
        node("dct0040-sim", "--link", link, "--baud", "2000000", "--params", params, "--chest-height", chest_height,
             "--speed", speed, "--clock", sim_time),
        # The link appears within a second; the nodes retry the port anyway.
        TimerAction(period=1.0, actions=[
            # controller:=composed: the controller in the bridge's serial thread, serving
            # /cpr/cpr_controller from the bridge process; its gains with the node prefix.
            node("cpr-dct0040-bridge", *ros_args, "-p", ["port:=", link], "-p", ["controller:=", controller],
                 "-p", ["cpr_controller:kp:=", kp], "-p", ["cpr_controller:kd:=", kd],
                 "-p", ["cpr_controller:use_sim_time:=", sim_time]),
            # URDF, /tf_static and /tf for RViz2 and Foxglove. Not critical to the loop (it
            # only observes): respawned if it dies, CPR goes on.
            observer("cpr-state-publisher", *ros_args),
            node("cpr-ik", *ros_args),
            node("cpr-controller", *ros_args, "-p", ["kp:=", kp], "-p", ["kd:=", kd],
                 condition=separate),
        ]),
        TimerAction(period=3.0, actions=[
            node("cpr-trajectory", *ros_args, "-p", ["mode:=", mode], "-p", "auto_start:=true"),
            # Safety supervisor: trips the latched /cpr/estop on any limit.
            node("cpr-supervisor", *ros_args),
        ]),
    ])
