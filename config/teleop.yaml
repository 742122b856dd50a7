# fuzzy-irl teleop --ros-args --params-file config/teleop.yaml   (in a terminal: it reads keys)
# (the specs, with ranges: PARAMS in fuzzy_irl_ros/nodes/teleop.py; every parameter is read-only)
teleop:
  ros__parameters:
    linear_step: 0.05       # linear speed change per key (m/s; (0, 10])
    angular_step: 0.5       # angular speed change per key (rad/s; (0, 100])
    max_linear: 0.5         # |linear.x| clamped to this (m/s; (0, 10])
    max_angular: 4.0        # |angular.z| clamped to this (rad/s; (0, 100])
    publish_rate_hz: 20.0   # cmd_vel messages per second while driving (1..1000; above 1/cmd_timeout_s of the simulator)
    starts: [-0.5, 0.0, 0.0, 0.0, 0.0]  # chosen starts for key c: robot_x, robot_y, robot_theta, ball_x, ball_y per
                            # start (field frame, m and rad), used in turn; [] = none;
                            # default: the simulator's world at start-up, the ball straight ahead
    seed: -1                # seed of the random starts of key n (-1 = a fresh one, logged; 0..2^31-1)
    key_rate_hz: 30.0       # keys per second beyond which keys are dropped (1..10000); stop, end, quit never are
    key_burst: 30           # keys accepted at once before key_rate_hz applies (1..100000)
    reset_timeout_s: 5.0    # wait this long for the simulator's reset answer (0.1..600 s)
    warn_period_s: 10.0     # one warning per kind of bad input per this period (0.1..3600 s)
    config: ""              # soccer world YAML (the field the starts must lie in); "" = packaged config/soccer.yaml
