"""Sweeps over a family of runs: the fixation envelope (``envelope``), the gait sweep
(``gaits``), the plants that differ from the model (``robustness``), the passages
(``passages``) and the planner's maps (``planner_maps``)."""
