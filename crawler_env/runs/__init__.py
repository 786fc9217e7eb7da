"""Running controllers on the envs: the one rollout loop (``rollout``), the batch
runner (``batch``: this process, a process pool or Ray), the paper's maneuver
(``maneuver``), gaits in closed loop (``crawl``), narrow passages (``passages``) and the
held-out evaluations (``evaluation``, ``locomotion_eval``)."""
