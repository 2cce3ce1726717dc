"""What the chapters draw and tabulate: support code that is not a lesson in itself.

* :mod:`cartpole_course.chapters.claims`: a source's claims beside ours, each
  verdict computed (:class:`~cartpole_course.chapters.claims.Claim`);
* :mod:`cartpole_course.chapters.sources`: the numbers the seed documents
  print, transcribed once;
* one module per chapter that needs more than a few lines (``rl``, ``rewards``,
  ``lqr``, ``swingup``): plots and tables of stored or live results.

The studies themselves (training, testing, storing) are in
:mod:`cartpole_course.studies`.
"""
