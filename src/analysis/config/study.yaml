# The study's parameters: one section per process of the graph (ros2 launch analysis
# study.launch.py and `experiment` pass this file with --params-file), and the experiment
# driver's defaults (section `experiment`). Values follow ../shared/experiment-spec.md.
planner:
  ros__parameters:
    mu: 0.0
    poles: [-20.0, -200.0]
    lambda: 0.0            # 0.0: the slower pole of `poles`
    estimator: eq29
    knots: 60
    horizon: 1.0
    target: 5.0
    sample_rate: 1000.0
    design: weighted_sum
controller:
  ros__parameters:
    poles: [-20.0, -200.0]
sim:
  ros__parameters:
    mode: lockstep
    dt: 0.001
    flight_duration: 1.0
    command_timeout: 2.0
experiment:
  ros__parameters:
    # the paper's four eigenvalue pairs, flattened [p1, p2, p1, p2, ...]
    poles: [-10.0, -100.0, -20.0, -200.0, -30.0, -300.0, -50.0, -500.0]
    sweep_points: 41
    search_tol: 1.0e-6
