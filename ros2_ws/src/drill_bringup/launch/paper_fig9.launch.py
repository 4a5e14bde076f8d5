"""Fig. 9 on a machine with launch_ros (not available on the pip-installed ROS here).

ros2 launch drill_bringup paper_fig9.launch.py   # then, in another shell:
ros2 service call /drill/switch_controller drill_msgs/srv/SwitchController \
  "{activate_controller: smc3, strictness: 2, activate_at: 33.0}"
ros2 service call /drill/start std_srvs/srv/Trigger
Here, use: ros2 run drill_bringup scenario fig9_smc3 (does all of the above and records).

The launch ends by itself when the plant's run ends (completed or failed): every other node
then gets one SIGINT, and the recorder finishes its bag (a second Ctrl-C does not interrupt it).
"""
from launch import LaunchDescription
from launch.actions import EmitEvent, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch_ros.actions import Node


def generate_launch_description():
    """The Fig. 9 run: plant, controllers, recorder; it ends when the plant's run ends."""
    plant = Node(package="drill_plant", executable="plant", parameters=[{
        "clock_mode": "lockstep", "duration": 200.0, "initial_controller": "constant",
        "wait_for_start": True, "recorder": "drill_recorder"}])
    return LaunchDescription([
        Node(package="drill_tools", executable="record", parameters=[{"bag": "bags/fig9_launch"}]),
        Node(package="drill_controller", executable="constant", name="constant",
             parameters=[{"torque": 3300.0}]),
        Node(package="drill_controller", executable="smc3", name="smc3"),
        plant,
        RegisterEventHandler(OnProcessExit(target_action=plant, on_exit=[
            EmitEvent(event=Shutdown(reason="the plant's run ended"))])),
    ])
