# fuzzy-irl simulator --ros-args --params-file config/simulator.yaml
simulator:
  ros__parameters:
    mode: lockstep          # lockstep (one control period per /soccer/action) | realtime (wall timer)
    rate_hz: 50.0           # realtime: ticks per second (1..1000); runtime-changeable
    marker_rate_hz: 2.0     # /soccer/markers rate (0 = off); runtime-changeable
    cmd_timeout_s: 0.5      # realtime: a command older than this means stop
    config: ""              # SoccerConfig YAML; "" = packaged config/soccer.yaml
    physics_preset: config  # config (YAML dt/substeps) | fast (dt 0.02 x 5) | accurate (dt 0.005 x 20)
    worlds: 1               # batched lockstep: independent worlds on /soccer/batch/{action,reset,state} (1..256)
    batch_seed: 0           # batched lockstep: world i's random starts (code 255) come from default_rng([batch_seed, i])
