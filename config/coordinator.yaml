# fuzzy-irl coordinator --ros-args --params-file config/coordinator.yaml
# IRL coordinator (fuzzy_irl_ros/nodes/coordinator.py): μ_E from /demo/..., ω updates with IrlLoop.
coordinator:
  ros__parameters:
    method: fuzzy              # projection | ensemble | dissimilarity | fuzzy
    fuzzy_features: true       # μ_E over fuzzy memberships; must equal the learner's fuzzy
    reading: ours              # engine.readings (rule options): ours | paper
    min_demo_episodes: 3       # complete demo episodes before IRL starts
    min_episode_poses: 2       # pose pairs an episode needs (drops the simulator's start-up episode 0)
    mu_gamma: 0.95             # discount of μ (eq. 3)
    max_iterations: 100        # then phase failed
    epsilon: 0.001             # ‖Δμ‖ threshold recorded in the loop (informative)
    seed: 0
    demo_idle_s: 1.5           # demo stream quiet this long → episode complete / IRL may start
    status_period_s: 1.0       # IrlStatus period
    checkpoint: ""             # JSON path; resumed on start if it exists
    config: ""                 # soccer YAML; empty = packaged config/soccer.yaml
