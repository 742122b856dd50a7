"""The robot-soccer IRL task of §4.3–4.4 (Tables 4–5): one home for its definitions.

The batch experiment (``fuzzy-irl experiment soccer``) and the ROS node graph (coordinator and learner) both use
exactly these; docs/method.md, "Soccer", states every choice. Modules, from the bottom up:

* :mod:`.state_space` — the learner's state x (the paper's (angle, distance), or goal-aware with the field goal's
  bearing), its cells and its fuzzy grid: the one owner of the discretisation (:class:`StateSpace`,
  :data:`STATE_SPACES`);
* :mod:`.match` — the "matches the expert" tests (frontal touch, scoring) and :func:`matches`, which picks the
  task's (:data:`MATCH_TESTS`);
* :mod:`.settings` — :class:`SoccerSettings`, everything that defines a task besides the world;
* :mod:`.features` — φ(x): one-hot cells or fuzzy memberships, in Python and compiled;
* :mod:`.starts` — held-out starts, exploring starts, each Q-learning round's start;
* :mod:`.evaluation` — :class:`SoccerEvaluation`, a policy's μ_i and rollout outcomes;
* :mod:`.task` — :class:`SoccerTask`, μ_E from demonstration episodes cut at the expert's first touch;
* :mod:`.worlds` — worlds for the engine's loops: in-process pymunk (:class:`PymunkWorlds`) and the transition
  model (:class:`ModelWorlds`);
* :mod:`.rollouts` — greedy rollouts in compiled code;
* :mod:`.policy` — one IRL iteration's policy: the Q-learner, its training and its evaluation;
* :mod:`.learner` — the batch experiment's learner (compiled Q-learning on the model);
* :mod:`.baselines` — the expert, random and behaviour-cloning policies;
* :mod:`.recordings` — demonstration episodes from a stream of stamped poses (a replayed bag, a live robot).

The names below are the package's public interface.
"""

from .evaluation import SoccerEvaluation
from .match import MATCH_TESTS, matches, scored, steps_to_goal
from .policy import evaluate_policy, evaluate_scoring, learn_policy, play_out, soccer_agent
from .settings import LEARNERS, SoccerSettings
from .starts import HELDOUT_SEED, heldout_starts
from .state_space import STATE_SPACES, StateSpace, soccer_grid
from .task import SoccerTask, demonstrations_task, task_from_episodes
from .worlds import Frame, ModelWorlds, PymunkWorlds

__all__ = ["Frame", "HELDOUT_SEED", "LEARNERS", "MATCH_TESTS", "ModelWorlds", "PymunkWorlds", "STATE_SPACES",
           "SoccerEvaluation", "SoccerSettings", "SoccerTask", "StateSpace", "demonstrations_task",
           "evaluate_policy", "evaluate_scoring", "heldout_starts", "learn_policy", "matches", "play_out", "scored",
           "soccer_agent", "soccer_grid", "steps_to_goal", "task_from_episodes"]
