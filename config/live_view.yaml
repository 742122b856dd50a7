# fuzzy-irl live_view --ros-args --params-file config/live_view.yaml
# (the specs, with ranges: PARAMS in fuzzy_irl_ros/nodes/live_view.py, or `ros2 param describe /live_view <name>`;
#  every parameter is read-only: fixed at start-up)
live_view:
  ros__parameters:
    host: 127.0.0.1         # address the Foxglove WebSocket server binds (0.0.0.0: every interface)
    port: 8765              # WebSocket port (0..65535; 0 = any free port, logged)
    scene_rate_hz: 20.0     # scene frames per second from the newest poses (1..60); frames in between are dropped
    static_period_s: 1.0    # field, starts and paths sent again this often (0.1..60) and when a client subscribes
    image_cell_px: 8        # pixels per ω cell in the ω image (1..64)
    client_publish: true    # accept velocity commands from the Foxglove Teleop panel (clientPublish capability)
    teleop_topic: /cmd_vel  # Foxglove topic the Teleop panel publishes on (the shipped layout's); forwarded to cmd_vel
    max_linear: 0.5         # client commands clamped to |linear.x| <= this (m/s; (0, 10])
    max_angular: 4.0        # client commands clamped to |angular.z| <= this (rad/s; (0, 100])
    cmd_rate_hz: 50.0       # at most this many cmd_vel messages per second (1..1000); the newest command wins
    warn_period_s: 10.0     # one warning per kind of bad client input per this period (0.1..3600 s)
    config: ""              # soccer world YAML (field geometry); "" = packaged config/soccer.yaml
