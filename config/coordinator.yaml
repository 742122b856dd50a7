# fuzzy-irl coordinator --ros-args --params-file config/coordinator.yaml
# IRL coordinator (fuzzy_irl_ros/nodes/coordinator.py): owns the run. μ_E from the demonstrations on /demo/...,
# the task (sent to the learner on /irl/task), ω updates with engine.loop.IrlLoop, checkpoint after every
# iteration. The run's settings take effect at the next run; a checkpointed run resumes with the same settings.
# Every parameter the node declares is here, with its default (test/nodes/test_config_files.py checks it); the
# specs with ranges: PARAMS in fuzzy_irl_ros/nodes/coordinator.py, or `ros2 param describe /coordinator <name>`.
# Not here: reward_weights, the coordinator's output (the current ω), which cannot be set.
coordinator:
  ros__parameters:
    method: fuzzy              # IRL update rule (engine.methods): projection | ensemble | dissimilarity | fuzzy
    reading: ours              # engine.readings (rule options): paper | ours | extended
    fuzzy_features: true       # φ: fuzzy memberships (true) or one-hot cells, for μ_E and the learner's Q
    gamma: 0.9                 # discount of μ (eq. 3) and of the learner's Q-learning, in [0, 1)
    tolerance: 0.25            # match touch: the touch within ceil((1 + tolerance) x T_E) steps
    front_bins: 1              # match touch: the ball within ± this many angle bins of straight ahead at the touch
    match: touch               # the match test: touch (a frontal touch within the touch caps) | score (a goal
                               # within ceil(score_factor x the expert's steps to the goal) from every demo start)
    score_factor: 1.5          # match score: steps allowed to score, as a multiple of the expert's
    state: paper               # the learner's state: paper (ball angle, distance) | goal (also the goal's bearing)
    bearing_bins: 12           # state goal: bins of the goal's bearing
    exploring_starts: -1       # Q-learning also starts every other round from this many seeded random starts
                               # (-1: the state's default, 0 for paper, 1000 for goal)
    demo_episodes: 3           # first N demo episodes with a touch: μ_E and the learner's starts
    min_episode_poses: 2       # pose pairs an episode needs (drops the simulator's start-up episode 0)
    episode_gap_s: 1.0         # a recording without episode markers: a gap longer than this between pose stamps
                               # starts a new episode
    max_iterations: 100        # then phase failed
    epsilon: 0.001             # ‖Δμ‖ threshold recorded in the loop (informative)
    seed: 0                    # seed of ω₀ (random-init readings)
    demo_idle_s: 1.5           # demo stream quiet this long → the recording is complete
    status_period_s: 1.0       # IrlStatus period (wall clock); read-only
    request_retry_s: 2.0       # re-send the iteration request if no answer came for this long; read-only
    checkpoint: ""             # "" = $ROS_HOME/fuzzy_irl_ros/coordinator/checkpoint.json; read-only
    resume: true               # resume the checkpoint's run if unfinished and with these settings; read-only
    learners: 1                # learner answers that complete iteration 1 (later: those that answered the one
                               # before, plus any that joined); each learner has its own simulator
    learner_timeout_s: 30.0    # after an iteration's first answer, wait this long for the other learners' answers
    autostart: true            # start a run once the demonstrations are complete (false: only an irl/run goal does)
    config: ""                 # soccer YAML (the grid); empty = packaged config/soccer.yaml; read-only
