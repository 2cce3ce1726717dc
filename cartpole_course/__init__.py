"""Cart-Pole: from LQR to reinforcement learning - the course's package.

The front door: chapters import what they need from here (or from a named
submodule such as :mod:`cartpole_course.symbolic` or
:mod:`cartpole_course.lqr`), never from a private module.
"""

from .params import INTEGRATORS, CartPoleParams
from .physics import derivatives, step
from .linearization import linearize
from .lqr import *  # noqa: F401,F403  (names listed in lqr.__all__)
from .simulate import *  # noqa: F401,F403
from .plotting import *  # noqa: F401,F403
from .metrics import *  # noqa: F401,F403
from . import checks, envs, lqr, metrics, rl, symbolic  # noqa: F401  (envs registers the environment)

__version__ = "0.1.0"
