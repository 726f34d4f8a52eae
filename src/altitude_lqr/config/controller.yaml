# Parameters of the controller node `controller` (altitude_lqr/controller_node.py).
# ROS parameters are typed: write every value as a float (2160.0, not 2160).
# Law, its parameters and the model are refused while a flight runs.
controller:
  ros__parameters:
    law: lqr_poles          # lqr_poles | lqr_weights | pid | lqr_feedforward | a registered law
    lqr_poles:              # the paper, Eq. (13) with N1 = k1: k1 = M p1 p2, k2 = -M (p1 + p2)
      p1: -20.0
      p2: -200.0
    lqr_weights:            # LQR of (y - r, v), input u1 + u2 - M g: Q = diag(q_y, q_v), R = r
      q_y: 4665600.0        # = r M^2 p1^2 p2^2 for (-20, -200)
      q_v: 11780.64         # = r M^2 (p1^2 + p2^2)
      r: 1.0
    pid:                    # M g + kp (r - y) + ki int(r - y) - kd v
      kp: 2160.0
      ki: 0.0
      kd: 118.8
      i_limit: 0.0          # anti-windup clamp of the integral [m s]; 0 = none
      lambda: 0.0           # 0 = slower root of M s^2 + kd s + kp
    lqr_feedforward:        # M g + k1 (r - y) + k2 (v_ref - v) + ff M a_ref
      p1: -20.0
      p2: -200.0
      ff: 1.0
    rate: 1000.0            # controller rate [Hz] (integral of the PID)
    mass: 0.54              # model M [kg]
    arm: 0.12164            # d [m]
    gravity: 9.81           # g [m/s^2]
    kp_x: 100.0             # Eq. (15)
    kd_x: 10.0
    kp_q: 100.0             # Eq. (16)
    kd_q: 80.0
    max_reference_poses: 100000
