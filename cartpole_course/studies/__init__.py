"""The course's studies: full-size reproductions, one command each, stored in ``results/``.

::

    python -m cartpole_course.studies --list
    python -m cartpole_course.studies slide --full     # writes results/slide/
    python -m cartpole_course.studies slide            # the book's budget, into _build/studies/

Each study module of this package registers its studies with
:func:`~cartpole_course.studies._study.study` (a function
``run(budget, out)``, a ``book`` and a ``full`` budget of one type (a
:class:`Budget`, or a subclass whose own sizes are declared with :func:`size`),
and a ``verify`` that recomputes part of the stored results). A study's work
is a list of independent tasks (:func:`task`, :func:`run_tasks`), which
``--jobs N`` or ``--scheduler ADDR`` runs elsewhere with the same results. The
chapters read the stored results with :func:`load_results` and the readers of
:mod:`cartpole_course.stored`; the plots and claims tables that chapters draw
from them live in :mod:`cartpole_course.chapters`.
"""

from ._study import (RESULTS, Budget, Check, StaleResults, StoredStudy, Study, UnknownStudy, get_study, jsonable,
                     load_results, run_order, run_study, seal_stored, size, studies, study)
from ._tasks import run_tasks, running_on, task

__all__ = ["RESULTS", "Budget", "Check", "StaleResults", "StoredStudy", "Study", "UnknownStudy", "get_study",
           "jsonable", "load_results", "run_order", "run_study", "run_tasks", "running_on", "seal_stored", "size",
           "studies", "study", "task"]
