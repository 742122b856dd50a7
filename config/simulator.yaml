# fuzzy-irl simulator --ros-args --params-file config/simulator.yaml
# (the specs, with ranges and when a run-time change takes effect: PARAMS in fuzzy_irl_ros/nodes/simulator.py,
#  or `ros2 param describe /simulator <name>`)
simulator:
  ros__parameters:
    mode: lockstep          # lockstep (one control period per /soccer/action) | realtime (a ticker thread at rate_hz, absolute monotonic deadlines); read-only
    rate_hz: 50.0           # realtime: ticks per second (1..1000); run-time change restarts the tick timer
    marker_rate_hz: 2.0     # /soccer/markers rate (0..60, 0 = off); run-time change restarts the marker timer
    cmd_timeout_s: 0.5      # realtime: a command older than this means stop (0..60, 0 = never); next tick
    config: ""              # SoccerConfig YAML; "" = packaged config/soccer.yaml; read-only
    physics_preset: config  # config (YAML dt/substeps) | fast (dt 0.02 x 5) | accurate (dt 0.005 x 20); read-only
    worlds: 0               # batched lockstep: batch worlds at start-up (0..256, 0 = none); read-only. They serve
                            # no one until a client calls /soccer/batch/configure, which replaces them with the
                            # number it asks for (1..256) and starts a new session
    batch_seed: 0           # batched lockstep: world i's random starts come from default_rng([batch_seed, i]);
                            # a run-time change applies at the next /soccer/batch/configure
