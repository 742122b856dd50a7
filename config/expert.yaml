# fuzzy-irl expert --ros-args --params-file config/expert.yaml
expert:
  ros__parameters:
    mode: lockstep        # lockstep: discrete SoccerExpert on /soccer/action | realtime: SoccerVelocityExpert on /cmd_vel
    episodes: 10          # episodes to run, then exit 0
    seed: 0               # episode i resets with randomize=true, seed=seed+i
    max_steps: 0          # episode cap in control periods (0 = config max_steps, 400)
    config: ""            # SoccerConfig YAML; "" = packaged config/soccer.yaml (same as the simulator's)
    start_delay_s: 1.0    # after the simulator is found (lets a recorder subscribe first)
    wait_timeout_s: 30.0  # exit 1 if no /soccer/reset service by then
