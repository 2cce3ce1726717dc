"""The system: the cart-pole itself, written once.

Parameters live one floor down (:mod:`cartpole_course.params`). Here:
:mod:`~.physics` (the batched equations of motion, bit for bit Gymnasium's
``CartPole-v1``), :mod:`~.symbolic` (the Lagrangian in sympy),
:mod:`~.linearization`, :mod:`~.simulate`, :mod:`~.task` and :mod:`~.rewards`
(one description of an episode: termination, truncation, reward), :mod:`~.envs`
(the Gymnasium environment) and :mod:`~.plotting` (pictures and animations of
the cart). Nothing here imports the controllers, the learners or the course.
"""
