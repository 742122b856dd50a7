"""Watch a run live: what the ``live_view`` node serves to the Foxglove app, without ROS.

The node (``fuzzy_irl_ros/nodes/live_view.py``) subscribes to the graph's topics and hands plain values to
:class:`~fuzzy_irl_ros.liveview.server.LiveView`, which serves the Foxglove WebSocket protocol with the
Foxglove SDK on a thread of its own, at bounded rates, dropping frames rather than queueing them.

Modules: :mod:`.channels` (the Foxglove topic names, shared with the layout), :mod:`.scene` (field, goal,
robot, ball and rollouts as SceneUpdate / FrameTransform messages), :mod:`.omega` (ω of a
Float64MultiArray layout as an image), :mod:`.frames` (latest-value slots and the bounded-rate pacer),
:mod:`.client_publish` (the Teleop panel's messages → a velocity command), :mod:`.server` (the server,
its channels and threads), :mod:`.layout` (the Foxglove layout file), :mod:`.wire` (decoding what was
sent, as a client does), :mod:`.render` (a picture of the scene from the same messages).
"""
