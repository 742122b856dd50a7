"""The single-robot soccer world of the paper's §4.3–4.4: one two-wheeled robot pushes a ball into a goal.

Modules, from the bottom up:

* :mod:`.config` — :class:`SoccerConfig`, every parameter of the world (``config/soccer.yaml``);
* :mod:`.actions` — the four discrete actions;
* :mod:`.hypot` — CPython's ``math.hypot``, bit for bit, as a compiled function;
* :mod:`.geometry` — angles, the ball seen from the robot, the field goal's bearing, the walls (compiled);
* :mod:`.rules` — the touch, the goal and the ends of an episode (compiled, one definition each);
* :mod:`.observation` — what the world reports after a reset or a step (compiled);
* :mod:`.chipmunk` — the compiled physics loop calling chipmunk's C API, and spaces built through it;
* :mod:`.world` — :class:`SoccerWorld`, the pymunk world;
* :mod:`.env` — :class:`SoccerEnv`, the gymnasium environment ``fuzzy_irl_ros:Soccer-v0`` (its docstring is the
  specification of the game);
* :mod:`.expert` — the scripted expert and its demonstrations;
* :mod:`.model` — the transition model of the ball seen from the robot, measured in the world;
* :mod:`.render` — pictures and GIFs of the field.

The learner's state space (which of the observed numbers it uses, and its cells) is the task's:
``fuzzy_irl_ros.tasks.soccer.state_space``. The names below are the package's public interface.
"""

from .actions import ACTION_NAMES, BACKWARD, FORWARD, N_ACTIONS, ROTATE_CCW, ROTATE_CW
from .config import DEFAULT_CONFIG_PATH, SoccerConfig
from .env import SoccerEnv
from .geometry import TWO_PI, relative_ball_from, wrap_angle
from .rules import TERMINAL_REASONS, TOUCH_EPS, ball_in_goal, ball_touched
from .world import SoccerWorld

__all__ = ["ACTION_NAMES", "BACKWARD", "DEFAULT_CONFIG_PATH", "FORWARD", "N_ACTIONS", "ROTATE_CCW", "ROTATE_CW",
           "SoccerConfig", "SoccerEnv", "SoccerWorld", "TERMINAL_REASONS", "TOUCH_EPS", "TWO_PI", "ball_in_goal",
           "ball_touched", "relative_ball_from", "wrap_angle"]
