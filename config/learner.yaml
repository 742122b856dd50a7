# fuzzy-irl learner --ros-args --params-file config/learner.yaml
# Soccer IRL learner (fuzzy_irl_ros/nodes/learner.py): Q-learning against the lockstep simulator.
learner:
  ros__parameters:
    rounds_per_iteration: 30   # ε-greedy training rounds per IRL iteration (each ω)
    max_steps: 50              # lockstep steps per training round
    eval_max_steps: 80         # steps per greedy evaluation rollout
    alpha: 0.5                 # Q-learning rate (0, 1]
    gamma: 0.9                 # Q-learning discount [0, 1)
    epsilon: 0.1               # exploration rate [0, 1]
    mu_gamma: 0.95             # discount of μ (eq. 3); must equal the coordinator's
    fuzzy: true                # fuzzy memberships (true) or crisp cells; must equal coordinator fuzzy_features
    warm_start: true           # keep Q across IRL iterations
    seed: 0
    step_timeout_s: 5.0        # wait for the simulator's reply to an action / reset
    # start poses, 5 numbers each: robot x, y, theta, ball x, y (graph/soccer_defs.py)
    train_starts: [-0.45, 0.0, 1.5707963267948966, 0.0, 0.0, -0.45, 0.0, -1.5707963267948966, 0.0, 0.0]
    eval_starts: [-0.45, 0.0, 1.5707963267948966, 0.0, 0.0, -0.45, 0.0, -1.5707963267948966, 0.0, 0.0]
    config: ""                 # soccer YAML; empty = packaged config/soccer.yaml
