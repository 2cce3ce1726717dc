"""Checkers for the exercise notebooks.

Each check cell of an exercise calls one of these with the student's function,
for example ``checks.riccati_step(my_riccati_step)``. A checker compares with
the package's reference implementation and either prints ``✓ Exercise N.M
passed.`` or raises :class:`CheckFailed` saying what was expected, what came
back and a hint.
"""

from ._core import CheckFailed, NotAttempted
from .eom import *  # noqa: F401,F403  (chapter 2)
from .linearisation import *  # noqa: F401,F403  (chapter 3)
from .lqr import *  # noqa: F401,F403  (chapter 4)
from .limits import *  # noqa: F401,F403  (chapter 5)
from .swingup import *  # noqa: F401,F403  (chapter 6)
from .rl import *  # noqa: F401,F403  (chapter 7)
from .rewards import *  # noqa: F401,F403  (chapter 8)
from .comparison import *  # noqa: F401,F403  (chapter 12)
