# fuzzy-irl recorder --ros-args --params-file config/recorder.yaml -p output:=bags/my_demo
recorder:
  ros__parameters:
    output: ""                 # bag directory ("" = rosbag2_<date>-<time>); must not exist or be empty
    topics: [/soccer/robot_pose, /soccer/ball_pose, /soccer/episode, /soccer/episode_start,
             /soccer/terminal, /soccer/event, /soccer/action, /cmd_vel]
    types: [""]                # "" = discover types from the graph; else one pkg/msg/Type per topic
    max_duration_s: 0.0        # 0 = until SIGINT/SIGTERM
    chunk_size: 65536          # bytes per MCAP chunk (uncompressed); a SIGKILL loses at most the open chunk
    flush_interval_s: 0.25     # ... or at most this long of data, whichever is less
    compression: zstd          # zstd | lz4 | none
    queue_depth: 1000          # subscription keep_last depth
    discovery_period_s: 0.2    # how often the graph is polled for types and the publishers' QoS
    overwrite: false           # replace the files of an existing bag directory
