# fuzzy-irl coordinator --ros-args --params-file config/coordinator.yaml
# IRL coordinator (fuzzy_irl_ros/nodes/coordinator.py): owns the run. μ_E from the demonstrations on /demo/...,
# the task (sent to the learner on /irl/task), ω updates with engine.loop.IrlLoop, checkpoint after every
# iteration. The run's settings take effect at the next run; a checkpointed run resumes with the same settings.
coordinator:
  ros__parameters:
    method: fuzzy              # projection | ensemble | dissimilarity | fuzzy
    reading: ours              # engine.readings (rule options): paper | ours | extended
    fuzzy_features: true       # φ: fuzzy memberships (true) or one-hot cells, for μ_E and the learner's Q
    gamma: 0.9                 # discount of μ (eq. 3) and of the learner's Q-learning
    tolerance: 0.25            # match: the touch within ceil((1 + tolerance) x T_E) steps
    front_bins: 1              # match: the ball within ± this many angle bins of straight ahead at the touch
    demo_episodes: 3           # first N demo episodes with a touch: μ_E and the learner's starts
    min_episode_poses: 2       # pose pairs an episode needs (drops the simulator's start-up episode 0)
    max_iterations: 100        # then phase failed
    epsilon: 0.001             # ‖Δμ‖ threshold recorded in the loop (informative)
    seed: 0
    demo_idle_s: 1.5           # demo stream quiet this long → the recording is complete
    status_period_s: 1.0       # IrlStatus period (wall clock)
    request_retry_s: 2.0       # re-send the iteration request if no answer came for this long
    checkpoint: ""             # "" = $ROS_HOME/fuzzy_irl_ros/coordinator/checkpoint.json
    resume: true               # resume the checkpoint's run if unfinished and with these settings
    config: ""                 # soccer YAML (the grid); empty = packaged config/soccer.yaml
