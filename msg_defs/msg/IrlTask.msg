# The IRL task of one run, owned by the coordinator and sent to its learners (LATCHED).
# Everything the coordinator and a learner must agree on is here, so they cannot disagree:
# a learner takes gamma, the feature map, warm start, the grid, the match test and the starts
# from this message, never from parameters of its own.
std_msgs/Header header
string run_id                  # random per run; every RewardWeights / FeatureExpectation of the run carries it
string method                  # IRL update rule (informative for the learner)
float64 gamma                  # discount of mu (eq. 3) and of Q-learning
bool fuzzy_features            # phi = triangular memberships (true) or one-hot cells (false); Q is the same view
bool warm_start                # Q-learning keeps Q across IRL iterations (the run's reading: ours true, paper false)
float64 fuzzy_width            # triangle half-width in cells (1 = the paper's Fig. 4)
bool absorbing                 # the touch state is absorbing in mu and in the Q target
string[] dimension_names       # feature dimensions: ["angle", "distance"] (the paper's state) or ["angle", "distance", "bearing"] (goal-aware)
uint32[] grid_shape            # cells per dimension, e.g. [18, 10] or [18, 10, 12]; weights are row-major over them
float64[] grid_upper           # upper edge per dimension (angle 2*pi, distance: last bin's nominal edge, bearing 2*pi)
float64 tolerance              # match: the touch within ceil((1 + tolerance) * expert_steps) steps
int32 front_bins               # match: the ball within +- front_bins angle bins of straight ahead at the touch
geometry_msgs/Pose2D[] robot_starts   # one per demonstration: the robot's start pose (field frame)
geometry_msgs/Point[] ball_starts     # the ball's start position (z unused)
uint32[] expert_steps          # T_E: the expert's control steps to its first touch, per start
float64 control_period_s       # the control period the expert's steps are counted in
geometry_msgs/Point goal       # centre of the goal mouth (field frame, y = 0): the goal-aware state's bearing points at it
string match                   # the match test: "touch" (tolerance, front_bins) or "score" (score_factor, expert_goal_steps)
float64 score_factor           # scoring match: a goal within ceil(score_factor * expert_goal_steps) steps
int32[] expert_goal_steps      # T_G: the expert's control steps to the goal, per start (-1: that demonstration did not score)
uint32 exploring_starts        # Q-learning also starts every other round from this many seeded random starts
