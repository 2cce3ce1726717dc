"""The course's machinery, on top of everything else: the exercises' generator (:mod:`~.exercisegen`),
their checkers (:mod:`~.checks`), the grader (:mod:`~.grade`), the book's pre-build and execution
times (:mod:`~.prebuild`, :mod:`~.exectimes`) and the tables and pictures the chapters show
(:mod:`~.chapters`). Nothing below imports it.

The old paths (``cartpole_course.checks``, ``python -m cartpole_course.grade``, ...) keep working
(:mod:`cartpole_course._aliases`).
"""
