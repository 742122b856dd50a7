"""The node graph's run logic, without ROS: what the coordinator and the learner decide, as plain classes.

The nodes (:mod:`fuzzy_irl_ros.nodes`) hold parameters, publishers and subscribers, the action server, timers
and logging, and hand every decision to these classes, which import neither rclpy nor a message package (so
``test/coordination`` tests them without DDS). Modules:

* :mod:`.run` — :class:`~.run.Run`: one run's identity, settings, task, μ_E, ``IrlLoop``, phase and origin,
  how it is stopped (canceled, preempted); :class:`~.run.RunTask`, the run as its learners see it;
* :mod:`.answers` — :class:`~.answers.AnswerLedger`: which learner answer counts for the expected iteration
  (another run's, iteration 0, one never requested, a re-sent or duplicate one), and when the iteration is
  complete;
* :mod:`.membership` — :class:`~.membership.Membership`: the learners an iteration waits for, joiners;
* :mod:`.mixture` — :func:`~.mixture.combined_evaluation`: μ of several learners' answers (the mixture policy);
* :mod:`.checkpoint` — the run and its task to and from JSON, written atomically, with a version check;
* :mod:`.requests` — :class:`~.requests.RequestBook`: the learner's current run, latest request, answer, done
  runs;
* :mod:`.worker` — :class:`~.worker.IterationWorker`: the learner's iteration thread (retries, Q snapshots);
* :mod:`.learner_state` — the learner's Q and RNG snapshot and its state file across restarts;
* :mod:`.waiting` — rate-limited "still waiting" notices;
* :mod:`.files` — atomic writes (temporary file, fsync, rename); :mod:`.vectors` — finite vectors of a length.
"""
