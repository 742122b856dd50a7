# Reward weights omega of one IRL iteration (one per feature cell); the learner's request.
# weights has prod(grid_shape) entries in row-major (C) order over dimension_names.
std_msgs/Header header
string run_id            # the run (IrlTask.run_id) this omega belongs to
uint32 iteration         # the IRL iteration that evaluates this omega (1 = omega_0)
string method            # e.g. "fuzzy", "projection"
string[] dimension_names # feature dimensions, e.g. ["angle", "distance"]
uint32[] grid_shape      # number of fuzzy sets per dimension
float64[] weights
