"""The package's ROS 2 node executables: name → ``module:main``, in one place.

setup.py installs each as a console script (and ``lib/fuzzy_irl_ros/<name>`` for ``ros2 run``), ``fuzzy-irl
<name>`` runs it, and the tests check every one (its install, its parameter file ``config/<name>.yaml``). This
module imports nothing, so setup.py can load it from its path before the package is installed.
"""

NODE_EXECUTABLES = {
    "simulator": "fuzzy_irl_ros.nodes.simulator:main",
    "expert": "fuzzy_irl_ros.nodes.expert:main",
    "recorder": "fuzzy_irl_ros.nodes.recorder:main",
    "expert_player": "fuzzy_irl_ros.nodes.expert_player:main",
    "learner": "fuzzy_irl_ros.nodes.learner:main",
    "coordinator": "fuzzy_irl_ros.nodes.coordinator:main",
    "live_view": "fuzzy_irl_ros.nodes.live_view:main",
    "teleop": "fuzzy_irl_ros.nodes.teleop:main",
}
