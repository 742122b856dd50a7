# fuzzy-irl learner --ros-args --params-file config/learner.yaml
# Soccer IRL learner (fuzzy_irl_ros/nodes/learner.py): Q-learning against the lockstep simulator on the
# batch soccer experiment's task (experiments/soccer.py): episodes from the demonstration starts the
# coordinator publishes on /irl/demo_starts until the first touch of the ball (absorbing touch state).
# rounds_per_iteration counts all rounds of an iteration, also when they run batched (worlds > 1).
learner:
  ros__parameters:
    rounds_per_iteration: 30   # ε-greedy training rounds per IRL iteration (each ω); round r from demo start r mod k
    max_steps: 60              # lockstep steps per training round (cap; a round ends at the first touch)
    worlds: 8                  # read-only: lockstep worlds; 1 = single world (~270 steps/s), N > 1 = the simulator's
                               # batched lockstep, N rounds at once (8: ~2,000-2,600 steps/s here); the simulator
                               # must be started with the same worlds (the learner logs an error otherwise)
    alpha: 0.7                 # Q-learning rate (0, 1] (batch soccer experiment: 0.7)
    gamma: 0.9                 # discount of Q-learning and of μ (eq. 3) [0, 1); must equal the coordinator's gamma
    epsilon: 0.05              # exploration rate [0, 1] (batch: 0.05)
    tolerance: 0.25            # match: touch within ceil((1 + tolerance) x expert steps to touch); = greedy rollout cap
    front_bins: 1              # match: the ball within ± this many angle bins of straight ahead at the touch
    fuzzy: true                # fuzzy memberships (true) or crisp cells; must equal coordinator fuzzy_features
    warm_start: true           # keep Q across IRL iterations
    seed: 0
    step_timeout_s: 5.0        # wait for the simulator's reply to an action / reset
    config: ""                 # soccer YAML; empty = packaged config/soccer.yaml
