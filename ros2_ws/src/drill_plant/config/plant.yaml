# Example parameters file: ros2 run drill_plant plant --ros-args --params-file <this file>
drill_plant:
  ros__parameters:
    preset: liu
    initial_weight_on_bit: 35000.0   # [N]
    publish_rate: 100.0              # [Hz]
    clock_mode: realtime
    initial_controller: constant
    initial_torque: 3300.0           # [N m]
    fallback: hold
    max_torque: 50000.0              # [N m] drive rating
