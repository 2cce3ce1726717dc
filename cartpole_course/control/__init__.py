"""Optimal control of the cart-pole (Part II): LQR and its design, margins, Lyapunov estimates, MPC,
swing-up by search, energy shaping and partial feedback linearisation, basins of attraction, metrics.

Built on :mod:`cartpole_course.system`; nothing here imports the learners, the LQR-trees, the
comparison or the course.
"""
