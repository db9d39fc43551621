"""drlplan: path planning for car-like (Ackermann) robots.

Importing the package registers the Gymnasium environment ``drlplan/Nav-v0``.
"""

import os

# numba's OpenMP threads spin while idle by default; beside other busy processes (a learner, other simulators)
# every parallel kernel then waits for descheduled threads and runs several times slower. Passive waiting
# costs microseconds. It must be set before the first parallel kernel runs; a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from drlplan.errors import InputError  # noqa: E402
from drlplan.rl.registration import register_envs  # noqa: E402

__version__ = "0.1.0"

register_envs()

__all__ = ["InputError", "__version__"]
