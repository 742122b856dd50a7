# Reward weights learned by the IRL learner (one per fuzzy feature cell).
# weights has prod(grid_shape) entries in row-major (C) order over dimension_names.
std_msgs/Header header
uint32 iteration
string method            # e.g. "ensemble_fuzzy", "max_margin", "projection"
string[] dimension_names # feature dimensions, e.g. ["angle", "distance"]
uint32[] grid_shape      # number of fuzzy sets per dimension
float64[] weights
