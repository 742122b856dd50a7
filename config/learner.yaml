# fuzzy-irl learner --ros-args --params-file config/learner.yaml
# Soccer IRL learner (fuzzy_irl_ros/nodes/learner.py): answers the coordinator's iteration requests with
# Q-learning against the simulator's batched lockstep. The task (γ, feature map, warm start — the coordinator's
# reading —, grid, match test, demo starts) comes from the coordinator on /irl/task: the learner has no
# parameters for it.
# Every parameter the node declares is here, with its default (test/nodes/test_config_files.py checks it).
learner:
  ros__parameters:
    rounds_per_iteration: 30   # ε-greedy training rounds per IRL iteration; round r from demo start r mod k
    max_steps: 60              # lockstep steps per training round (cap; a round ends at the first touch)
    alpha: 0.7                 # Q-learning rate [0, 1]
    epsilon: 0.05              # exploration rate [0, 1]
    seed: 0                    # exploration and tie-breaking (takes effect at the next run)
    worlds: 8                  # batched-lockstep worlds asked of the simulator at each session start
    step_timeout_s: 5.0        # the simulator must answer one lockstep request within this
    retry_s: 1.0               # after the simulator stopped answering: retry the iteration this often
    state_file: ""             # Q + RNG after each iteration; "" = $ROS_HOME/fuzzy_irl_ros/learner/learner_state.json
    q_learning_on: simulator   # where the training rounds run: simulator (lockstep) | model (the transition model
                               # measured from the world of config); the rollouts always run on the simulator
    config: ""                 # soccer YAML the model is measured from (the simulator's world); "" = packaged
                               # config/soccer.yaml; read-only
