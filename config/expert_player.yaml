# fuzzy-irl expert_player --ros-args --params-file config/expert_player.yaml
expert_player:
  ros__parameters:
    bag: bags/soccer_expert_demo   # bag directory or .mcap file
    topic_prefix: demo             # replayed topics: demo/soccer/robot_pose, ... (relative: under the namespace)
    rate: 1.0                      # x recorded timing; 0 = as fast as possible (bursts)
    loop: false
    topics: [""]                   # bag topics to play ("" = all)
    # topics the bag must have, with their types ([""] = none: any bag); a played /soccer/* topic must have
    # its soccer type in any case
    expect_types: [/soccer/robot_pose=geometry_msgs/msg/PoseStamped,
                   /soccer/ball_pose=geometry_msgs/msg/PoseStamped,
                   /soccer/episode=std_msgs/msg/UInt32]
    wait_for_subscribers: 1        # wait until each publisher of wait_topics has this many subscribers (0: play at once)
    wait_topics: [/soccer/robot_pose, /soccer/ball_pose, /soccer/episode, /soccer/episode_start]  # what a coordinator reads
    wait_timeout_s: 300.0          # then exit 1
    start_delay_s: 0.5             # discovery pause after creating the publishers and after the subscribers matched
    burst_pause_s: 0.005           # rate 0: pause after each burst
    burst: 20                      # rate 0: messages back to back, then burst_pause_s
    queue_depth: 1000              # publisher keep_last depth (a volatile topic: at least its message count)
    ack_timeout_s: 60.0            # at the end, wait this long for every subscriber's acknowledgements (else exit 1)
