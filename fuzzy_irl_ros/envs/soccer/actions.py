"""The robot's discrete actions, each held for one control period (``SoccerWorld.step_discrete``)."""

FORWARD, BACKWARD, ROTATE_CW, ROTATE_CCW = 0, 1, 2, 3
ACTION_NAMES = ("forward", "backward", "rotate_cw", "rotate_ccw")
#: the number of discrete actions: 0 forward, 1 backward, 2 rotate clockwise (θ decreases), 3 anticlockwise
N_ACTIONS = len(ACTION_NAMES)
