"""Reinforcement learning: the training script (``train``), seed and learning-rate
trials (``tune``) and the sharded vector env (``vec_env``)."""
