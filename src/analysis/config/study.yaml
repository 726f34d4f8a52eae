# The study's parameters: one section per process of the graph (ros2 launch analysis
# study.launch.py and `experiment` pass this file with --params-file), and the experiment
# driver's defaults (section `experiment`). Values follow ../shared/experiment-spec.md.
planner:
  ros__parameters:
    mu: 0.0
    controller: 'lqr_poles:p1=-20,p2=-200'   # the controller the design is for
    lambda: 0.0            # 0.0: the law's equivalent eigenvalue (lqr_poles: slower pole)
    estimator: eq29
    knots: 60
    horizon: 1.0
    target: 5.0
    sample_rate: 1000.0
    design: weighted_sum
controller:
  ros__parameters:
    law: lqr_poles
    lqr_poles:
      p1: -20.0            # ROS parameters are typed: write floats
      p2: -200.0
sim:
  ros__parameters:
    mode: lockstep
    dt: 0.001
    flight_duration: 1.0
    command_timeout: 2.0
experiment:
  ros__parameters:
    # the controllers studied (law:name=value,...): the paper's law at its four pairs
    controllers: ['lqr_poles:p1=-10,p2=-100', 'lqr_poles:p1=-20,p2=-200',
                  'lqr_poles:p1=-30,p2=-300', 'lqr_poles:p1=-50,p2=-500']
    sweep_points: 41
    search_tol: 1.0e-6
