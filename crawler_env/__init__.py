"""MuJoCo model and Gymnasium environment of the telescopic-link crawling robot."""

from crawler_env.builder import build_model, build_spec
from crawler_env.params import RobotParams
from crawler_env.physics import SupportMode, set_support_modes, support_modes

__version__ = "0.1.0"

__all__ = [
    "RobotParams",
    "SupportMode",
    "__version__",
    "build_model",
    "build_spec",
    "set_support_modes",
    "support_modes",
]

import gymnasium as _gym

ENV_ID = "CrawlerReconfigure-v0"
if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="crawler_env.env:CrawlerReconfigureEnv")
