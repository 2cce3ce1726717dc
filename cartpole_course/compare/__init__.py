"""Part IV, control against learning: every contestant on the same plant, from the same states.

The front door of the comparison chapter::

    from cartpole_course.compare import Plant, balance_trial, build_contestants, run, summarize

* :mod:`~cartpole_course.compare.protocol`: the one contestant protocol
  (:class:`Contestant`, :class:`ForcePolicy`, :class:`ActionPolicy`, :class:`GainsPolicy`);
* :mod:`~cartpole_course.compare.contestants`: the registry (:data:`ENTRIES`,
  :func:`build_contestants`), each entry built from its chapter's code and
  ``results/``, with a "not landed yet" row for a chapter that is missing;
* :mod:`~cartpole_course.compare.arena`: the one harness (:class:`Plant`,
  :class:`Trial`, :func:`run`) and the trials (balance, a basin grid, swing-up);
* :mod:`~cartpole_course.compare.measures`: the leader table's measures with
  bootstrap intervals over the shared states, the best of each column;
* :mod:`~cartpole_course.compare.robustness`: success against one change of the plant;
* :mod:`~cartpole_course.compare.cost`: compute per decision, lines of code;
* :mod:`~cartpole_course.control.quadratic_task`: the LQR problem for model-free
  learners of a linear policy, with the exact cost of a gain.
"""

from .arena import CENTRE_BAND, UPRIGHT_TOL, Episodes, Plant, Trial, balance_trial, grid_trial, run, swingup_trial
from .contestants import ENTRIES, Entry, Missing, SearchPolicy, build_contestants, get_entry, lqr_design
from .cost import decision_time, lines_of_code, single_member
from ..control.quadratic_task import QuadraticTask, exact_cost, gain_distance, identify_and_design
from .measures import BALANCE_COLUMNS, SWINGUP_COLUMNS, Column, Estimate, best_rows, format_table, summarize
from .protocol import ActionPolicy, Contestant, ForcePolicy, GainsPolicy, Needs, NotLanded
from .robustness import CHANGES, Change, changed_plant, redesign_applies, sweep

__all__ = [
    "ActionPolicy", "BALANCE_COLUMNS", "CENTRE_BAND", "CHANGES", "Change", "Column", "Contestant", "ENTRIES", "Entry",
    "Episodes", "Estimate", "ForcePolicy", "GainsPolicy", "Missing", "Needs", "NotLanded", "Plant", "QuadraticTask",
    "SWINGUP_COLUMNS", "SearchPolicy", "Trial", "UPRIGHT_TOL", "balance_trial", "best_rows", "build_contestants",
    "changed_plant", "decision_time", "exact_cost", "format_table", "gain_distance", "get_entry", "grid_trial",
    "identify_and_design", "lines_of_code", "lqr_design", "redesign_applies", "run", "single_member", "summarize",
    "sweep", "swingup_trial",
]
