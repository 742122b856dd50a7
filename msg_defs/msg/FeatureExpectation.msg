# Feature expectation of a policy (expert demonstrations or learner rollout).
string SOURCE_EXPERT="expert"
string SOURCE_LEARNER="learner"

std_msgs/Header header
string source            # one of the SOURCE_* constants
string run_id            # the run (IrlTask.run_id); a learner answer for another run is rejected
uint32 iteration         # the IRL iteration (RewardWeights.iteration) this answers; 0 = expert
float64[] mu             # discounted feature expectation
uint32 episodes          # episodes averaged into mu
bool matched             # the learner's own match verdict (the coordinator re-checks it from the rollouts)
uint32[] rollout_steps   # per start: control steps of the greedy rollout (to the first touch or the cap)
bool[] rollout_touched   # per start: the rollout touched the ball
uint32[] rollout_final_cells # per start: the grid cell of the rollout's last state
float64[] trajectory_xy  # flattened (x, y) pairs along the first greedy rollout
uint32[] trajectory_cells # grid cell index per step of the first rollout
int32[] rollout_goal_steps # per start: steps from the start to the goal when the policy played on (scoring match), -1: no goal; empty: not played on
float64[] ball_xy         # flattened (x, y) of the ball along the first rollout (played on, when rollout_goal_steps is set)
string learner          # the answering learner node's fully qualified name (several learners can answer one request)
float64 lockstep_steps_per_s # learner: its world steps per second on the simulator's lockstep in this iteration (0: expert)
