"""The course's studies: full-size reproductions, one command each, stored in ``results/``.

::

    python -m cartpole_course.studies --list
    python -m cartpole_course.studies slide --full     # writes results/slide/
    python -m cartpole_course.studies slide            # the book's budget, into _build/studies/

Each study module of this package registers its studies with
:func:`~cartpole_course.studies._study.study` (a function
``run(budget, out)``, a ``book`` and a ``full`` :class:`Budget`, and a
``verify`` that recomputes part of the stored results). The chapters read the
stored results with :func:`load_results`; the plots and claims tables that
chapters draw from them live in :mod:`cartpole_course.chapters`.
"""

from ._study import (RESULTS, Budget, Check, StaleResults, StoredStudy, Study, UnknownStudy, get_study, jsonable,
                     load_results, run_study, seal_stored, studies, study)

__all__ = ["RESULTS", "Budget", "Check", "StaleResults", "StoredStudy", "Study", "UnknownStudy", "get_study",
           "jsonable", "load_results", "run_study", "seal_stored", "studies", "study"]
