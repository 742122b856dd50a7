"""Ensemble-fuzzy inverse reinforcement learning for ROS 2.

Importing the package registers the gymnasium environments ``fuzzy_irl_ros:Maze-v0`` and
``fuzzy_irl_ros:Soccer-v0``; it does not import rclpy (the engine and environments are
pure Python + numpy; only ``fuzzy_irl_ros.nodes`` talks ROS).
"""

__version__ = "0.1.0"


def _register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    for env_id, entry_point in (
        ("Maze-v0", "fuzzy_irl_ros.envs.maze:MazeEnv"),
        ("Soccer-v0", "fuzzy_irl_ros.envs.soccer.env:SoccerEnv"),
    ):
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point)


_register_envs()
