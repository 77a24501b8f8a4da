"""One closed-loop flight: the episode loop, its result types, metrics and the contracts it keeps.

``episode.run_episode`` flies a world with a ``guidance.Guidance`` and hands plain data to a
``recorder.Recorder``; ``flight.fly`` resolves what a user asked for (world, planner, log) into one
such episode; ``results`` holds what a flight leaves. Above every stage and ``record``, below
``viz`` and ``experiments``.
"""
