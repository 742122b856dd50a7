# fuzzy-irl coordinator --ros-args --params-file config/coordinator.yaml
# IRL coordinator (fuzzy_irl_ros/nodes/coordinator.py): μ_E from /demo/..., ω updates with IrlLoop.
# Task = the batch soccer experiment's (experiments/soccer.py): each demo is cut at the expert's first
# touch of the ball (absorbing touch state); the starts + touch steps go to the learner on /irl/demo_starts.
coordinator:
  ros__parameters:
    method: fuzzy              # projection | ensemble | dissimilarity | fuzzy
    fuzzy_features: true       # μ_E over fuzzy memberships; must equal the learner's fuzzy
    reading: ours              # engine.readings (rule options): ours | paper
    demo_episodes: 3           # first N demo episodes with a touch: μ_E and the learner's starts
    min_episode_poses: 2       # pose pairs an episode needs (drops the simulator's start-up episode 0)
    gamma: 0.9                 # discount of μ_E (eq. 3); must equal the learner's gamma
    max_iterations: 100        # then phase failed
    epsilon: 0.001             # ‖Δμ‖ threshold recorded in the loop (informative)
    seed: 0
    demo_idle_s: 1.5           # demo stream quiet this long → episode complete / IRL may start
    status_period_s: 1.0       # IrlStatus period
    checkpoint: ""             # JSON path; resumed on start if it exists
    config: ""                 # soccer YAML; empty = packaged config/soccer.yaml
