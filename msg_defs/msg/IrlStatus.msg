# Progress of an IRL run (coordinator).
string PHASE_WAITING_FOR_DEMONSTRATIONS="waiting_for_demonstrations"
string PHASE_LEARNING="learning"
string PHASE_MATCHED="matched"
string PHASE_FAILED="failed"
string PHASE_CANCELED="canceled"

std_msgs/Header header
string run_id
uint32 iteration         # IRL iterations counted so far
string method
float64 delta_mu_norm    # ||mu_expert - mu_learner|| of the last iteration
float64 dissimilarity    # eq. (11), one scalar S over all features, of the last iteration
bool matched             # the last iteration matched the expert
string phase             # one of the PHASE_* constants
