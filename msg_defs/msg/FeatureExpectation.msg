# Feature expectation of a policy (expert demonstrations or learner rollout).
string SOURCE_EXPERT="expert"
string SOURCE_LEARNER="learner"

std_msgs/Header header
string source            # one of the SOURCE_* constants
uint32 iteration
float64[] mu             # discounted feature expectation
uint32 episodes          # episodes averaged into mu
bool matched             # learner's greedy path reproduced the expert's
float64[] trajectory_xy  # flattened (x, y) pairs along the greedy rollout
uint32[] trajectory_cells # grid/fuzzy cell index per trajectory step
