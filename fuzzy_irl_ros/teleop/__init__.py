"""Demonstrations driven by a person: the logic both drivers share, without ROS.

Two drivers command the simulator's robot in real time (``cmd_vel``): the terminal ``teleop`` node
(keys) and the Foxglove Teleop panel through the ``live_view`` node (client publish). Both pass every
command through :class:`~fuzzy_irl_ros.teleop.guard.CommandGuard` (non-finite values rejected, the
robot told to stop; values beyond the limits clamped) and report bad input through a
:class:`~fuzzy_irl_ros.ratelimit.WarningGate` (one warning per kind and period, not one per message).

Modules: :mod:`.guard` (limits, guard, rate-limited warnings), :mod:`.keys` (terminal bytes → key names →
actions), :mod:`.session` (the terminal driver's state: command, episode, key-rate limit), :mod:`.starts`
(chosen start poses), :mod:`.terminal` (raw terminal mode, restored on every exit).
"""
