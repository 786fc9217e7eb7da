"""The closed-loop controllers: the paper blocks of ``controllers`` run against
MuJoCo, the trained policies, and the registry every command reads (``registry``).

* ``analytic``: the paper's three-level control system (reference-input block, angle
  comparison, link control block of eq. 41);
* ``gait_controller``: the gait block on the locomotion envs;
* ``rl_policy``: trained Stable-Baselines3 policies, the shipped ones under ``policies/``.
"""
