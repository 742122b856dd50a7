"""The live view's Foxglove topics: what the server advertises, and what the layout shows.

These names are on the Foxglove side of the bridge and fixed: one ``live_view`` serves one graph, so the
shipped layout (``config/foxglove_layout.json``) works for a namespaced graph too (the node follows the
namespace on the ROS side; the server's name says which one).
"""

from __future__ import annotations

SCENE = "/scene"  # foxglove.SceneUpdate: field, goal, robot, ball, rollouts, starts, a caption
TF = "/tf"  # foxglove.FrameTransforms: field → robot
OMEGA_IMAGE = "/irl/omega_image"  # foxglove.RawImage (rgb8): ω over (angle, distance[, bearing])
OMEGA = "/irl/omega"  # json: the image's key (shape, dimension names, range, colour map)
ITERATIONS = "/irl/iterations"  # json, one message per IRL iteration: iteration, ‖Δμ‖, dissimilarity, matched
RUN = "/irl/run"  # json, every status: run id, phase, iteration, method, last ‖Δμ‖ and dissimilarity
ROLLOUTS = "/irl/rollouts"  # json, per learner answer: iteration, learner, steps, touched, goal steps
SIMULATOR = "/soccer/state"  # json: episode, last event, sim time, robot and ball pose, the command in force

#: the Teleop panel's topic (client publish): the layout preconfigures it, the node turns it into cmd_vel
TELEOP = "/cmd_vel"

#: the fixed frame of the scene, and the robot's frame
FIELD_FRAME = "field"
ROBOT_FRAME = "robot"
