"""Deep reinforcement learning for car-like robots: the array simulator and its Gymnasium environments.

``NavSim`` steps many robots at once; ``NavEnv`` (``drlplan/Nav-v0``) is one robot as a ``gymnasium.Env`` and
``NavVectorEnv`` the batched ``gymnasium.vector.VectorEnv``; ``SimConfig`` holds every setting.
"""

from drlplan.rl.config import SimConfig
from drlplan.rl.env import NavEnv
from drlplan.rl.registration import ENV_ID, register_envs
from drlplan.rl.reward import RewardWeights, compute_reward
from drlplan.rl.sim import NavSim
from drlplan.rl.tasks import SuccessCurriculum
from drlplan.rl.vector_env import NavVectorEnv

__all__ = ["ENV_ID", "NavEnv", "NavSim", "NavVectorEnv", "RewardWeights", "SimConfig", "SuccessCurriculum",
           "compute_reward", "register_envs"]
