# fuzzy-irl recorder --ros-args --params-file config/recorder.yaml -p output:=bags/my_demo
recorder:
  ros__parameters:
    output: ""                 # bag directory ("" = rosbag2_<date>-<time>); must not exist or be empty
    topics: [/soccer/robot_pose, /soccer/ball_pose, /soccer/episode, /soccer/episode_start,
             /soccer/terminal, /soccer/event, /soccer/action, /cmd_vel]
    types: [""]                # "" = discover types from the graph; else one pkg/msg/Type per topic
    max_duration_s: 0.0        # 0 = until SIGINT/SIGTERM
    chunk_size: 65536          # bytes per MCAP chunk
    flush_interval_s: 0.5      # a SIGKILL loses at most this long (or one chunk) of data
    compression: zstd          # zstd | lz4 | none
    queue_depth: 1000
    discovery_period_s: 0.2
    overwrite: false
