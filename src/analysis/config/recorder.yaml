# Parameters of the `recorder` node (analysis/recorder_node.py).
recorder:
  ros__parameters:
    # '' = results/bag_<UTC time> (a rosbag2 directory); a path ending in .mcap = one file
    output: ''
    topics:
      - /quad/state
      - /quad/thrust
      - /clock
      - /planner/reference
      - /planner/design_metrics
      - /controller/status
      - /sim/flight_events
    compression: zstd
    chunk_size: 1048576
    status_period: 0.5
