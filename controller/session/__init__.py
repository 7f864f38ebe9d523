"""The session layer: one connected robot and the runs on it, between the engine and the command line.

:func:`~.session.connect` opens a robot config's backend as a :class:`~.session.Session`, which checks
(:mod:`.check`), plays (:mod:`.run`, controlled through :mod:`.playback`), retimes (:mod:`.fix`) and tunes live
(:mod:`.tuning`); :mod:`.backends` is the registry of robots, :mod:`.robot` what the engine needs of a config
(limits, lag compensation), :mod:`.telemetry` what a run recorded. :mod:`.offline` checks and compiles without a
robot. The package ``servotween`` re-exports the public names.
"""
