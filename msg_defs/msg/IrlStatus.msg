# Progress of the IRL learner.
string PHASE_WAITING_FOR_DEMONSTRATIONS="waiting_for_demonstrations"
string PHASE_LEARNING="learning"
string PHASE_MATCHED="matched"
string PHASE_FAILED="failed"

std_msgs/Header header
uint32 iteration
string method
float64 delta_mu_norm    # ||mu_expert - mu_learner||
float64 dissimilarity    # trajectory dissimilarity learner vs expert
bool matched             # learner's greedy path reproduced the expert's
string phase             # one of the PHASE_* constants
