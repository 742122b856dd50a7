"""Task layer: each experiment's definitions (state, features, μ_E from episodes, the match test).

Below both the batch experiments (``fuzzy_irl_ros.experiments``) and the ROS nodes
(``fuzzy_irl_ros.nodes``), above the engine and the worlds; no ROS here.
"""
