# Parameters of the controller node `controller` (altitude_lqr/controller_node.py).
controller:
  ros__parameters:
    poles: [-20.0, -200.0]  # altitude closed-loop eigenvalue pair (p1, p2)
    mass: 0.54              # M [kg]
    arm: 0.12164            # d [m]
    gravity: 9.81           # g [m/s^2]
    kp_x: 100.0             # Eq. (15)
    kd_x: 10.0
    kp_q: 100.0             # Eq. (16)
    kd_q: 80.0
