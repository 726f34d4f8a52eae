# Parameters of the planner node (experiment spec defaults; pair (-20, -200)).
planner:
  ros__parameters:
    mu: 0.0
    controller: 'lqr_poles:p1=-20,p2=-200'   # law:name=value,... the design is for
    lambda: 0.0            # 0.0 = the law's equivalent eigenvalue (lqr_poles: slower pole)
    estimator: eq29        # eq29 | eq30 | eq24
    knots: 60
    horizon: 1.0
    target: 5.0
    sample_rate: 1000.0
    frame_id: map
    design: weighted_sum   # weighted_sum | closed_loop_optimal
    error_weight: 0.0
