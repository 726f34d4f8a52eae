# Parameters of the simulator node `sim` (quad_sim/sim_node.py); values of the study.
sim:
  ros__parameters:
    mode: lockstep          # 'lockstep' (deterministic) | 'realtime' (1 kHz wall clock)
    dt: 0.001               # zero-order-hold step [s]
    flight_duration: 1.0    # simulated seconds per flight (1000 steps)
    command_timeout: 2.0    # lockstep: wall seconds a step may wait for its command
    mass: 0.54              # M [kg]
    arm: 0.12164            # d [m]
    gravity: 9.81           # g [m/s^2]
