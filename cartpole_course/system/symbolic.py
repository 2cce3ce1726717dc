r"""The cart-pole's equations of motion, derived with sympy from the Lagrangian.

The model is a cart of mass :math:`m_c` on a frictionless rail and a uniform
rod of mass :math:`m_p` hinged on it. The rod is :math:`2\ell` long, so
:math:`\ell` is the distance from the pivot to its centre of mass (Gymnasium's
``length``) and its moment of inertia about the centre of mass is

.. math::

    I_\mathrm{cm} = \frac{m_p (2\ell)^2}{12} = \frac{m_p \ell^2}{3}.

The angle :math:`\theta` is 0 when the pole is upright and positive when it
leans towards :math:`+x` (Gymnasium's convention). A horizontal force :math:`F`
acts on the cart.

Every step of the derivation is a function, so that a chapter can show it one
step at a time: :func:`kinetic_energy` and :func:`potential_energy` give
:func:`lagrangian`; :func:`euler_lagrange_equations` applies

.. math::

    \frac{d}{dt}\frac{\partial \mathcal L}{\partial \dot q} - \frac{\partial \mathcal L}{\partial q}
    = F_q, \qquad F_x = F, \quad F_\theta = 0;

:func:`equations_of_motion` solves them for :math:`\ddot x` and
:math:`\ddot\theta`, and :func:`difference_from_gymnasium` proves that the result
is the closed form Gymnasium and the blog posts use (seed ``000``, the
blog post "Cart Pole Controllers"), which report ``003`` also derives from a Lagrangian with a uniform
rod. Results are derived once per process and cached; they are immutable sympy
objects.

Solving and simplifying takes seconds, and every process that linearises needs
it, so :func:`equations_of_motion` also keeps its result on disk (see
:func:`cache_dir`), keyed by this file's source and sympy's version: a changed
derivation or another sympy derives afresh. :func:`derive_equations_of_motion`
always derives.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
import sympy as sp

from .._validate import as_force, as_state, check_params
from ..params import CartPoleParams

__all__ = [
    "x", "x_dot", "theta", "theta_dot", "F", "x_ddot", "theta_ddot",
    "g", "m_c", "m_p", "ell", "STATE", "PARAMETERS",
    "pole_moment_of_inertia", "pole_com_position", "pole_com_velocity",
    "cart_kinetic_energy", "pole_translational_kinetic_energy",
    "pole_rotational_kinetic_energy", "kinetic_energy", "potential_energy",
    "lagrangian", "total_time_derivative", "euler_lagrange_equations",
    "equations_of_motion", "derive_equations_of_motion", "cache_dir", "gymnasium_closed_form", "difference_from_gymnasium",
    "state_derivative", "jacobians", "upright_jacobians", "blog_upright_jacobians",
    "as_numpy_function", "to_latex", "latex_derivation",
]

# --- symbols ----------------------------------------------------------------
x, x_dot, theta, theta_dot, F = sp.symbols("x x_dot theta theta_dot F", real=True)
x_ddot, theta_ddot = sp.symbols("x_ddot theta_ddot", real=True)
g, m_c, m_p, ell = sp.symbols("g m_c m_p ell", positive=True)

#: The state vector s = (x, x_dot, theta, theta_dot), in the package's order.
STATE = (x, x_dot, theta, theta_dot)
#: The physical parameters, in the order of :class:`CartPoleParams`' fields.
PARAMETERS = (g, m_c, m_p, ell)

_COORDS = (x, theta)            # generalised coordinates q
_SPEEDS = (x_dot, theta_dot)    # their rates
_ACCELS = (x_ddot, theta_ddot)  # and accelerations
_FORCES = (F, sp.Integer(0))    # generalised forces F_x, F_theta

_LATEX_NAMES = {
    x_dot: r"\dot{x}", theta_dot: r"\dot{\theta}",
    x_ddot: r"\ddot{x}", theta_ddot: r"\ddot{\theta}",
}


# --- energies ---------------------------------------------------------------
def pole_moment_of_inertia() -> sp.Expr:
    r"""Moment of inertia of the uniform rod about its centre of mass (kg m²).

    .. math:: I_\mathrm{cm} = \frac{m_p (2\ell)^2}{12} = \frac{m_p\ell^2}{3}
    """
    return sp.simplify(m_p * (2 * ell) ** 2 / 12)


def pole_com_position() -> sp.ImmutableMatrix:
    r"""Position (m) of the pole's centre of mass, shape (2, 1): horizontal, vertical.

    .. math:: p = \begin{bmatrix} x + \ell\sin\theta \\ \ell\cos\theta \end{bmatrix}

    The pivot is at height 0; θ = 0 is upright and θ > 0 leans towards +x.
    """
    return sp.ImmutableMatrix([x + ell * sp.sin(theta), ell * sp.cos(theta)])


def pole_com_velocity() -> sp.ImmutableMatrix:
    r"""Velocity (m/s) of the pole's centre of mass, shape (2, 1).

    .. math::

        \dot p = \begin{bmatrix} \dot x + \ell\dot\theta\cos\theta \\
                 -\ell\dot\theta\sin\theta \end{bmatrix}
    """
    return sp.ImmutableMatrix([total_time_derivative(c) for c in pole_com_position()])


def cart_kinetic_energy() -> sp.Expr:
    r"""Kinetic energy of the cart (J): :math:`E_\mathrm{kin,c} = \tfrac12 m_c \dot x^2`."""
    return m_c * x_dot**2 / 2


def pole_translational_kinetic_energy() -> sp.Expr:
    r"""Kinetic energy of the pole's centre of mass (J).

    .. math::

        E_{\mathrm{kin},p,\mathrm{trans}} = \tfrac12 m_p \lVert\dot p\rVert^2
        = \tfrac12 m_p\left(\dot x^2 + 2\ell\dot x\dot\theta\cos\theta + \ell^2\dot\theta^2\right)
    """
    v = pole_com_velocity()
    return sp.expand(sp.trigsimp(m_p * (v[0] ** 2 + v[1] ** 2) / 2))


def pole_rotational_kinetic_energy() -> sp.Expr:
    r"""Kinetic energy of the pole's rotation about its centre of mass (J).

    .. math:: E_{\mathrm{kin},p,\mathrm{rot}} = \tfrac12 I_\mathrm{cm}\dot\theta^2 = \tfrac16 m_p\ell^2\dot\theta^2
    """
    return pole_moment_of_inertia() * theta_dot**2 / 2


def kinetic_energy() -> sp.Expr:
    r"""Total kinetic energy :math:`E_\mathrm{kin}` of cart and pole, translation and rotation (J).

    .. math::

        E_\mathrm{kin} = \tfrac12 (m_c + m_p)\dot x^2 + m_p\ell\dot x\dot\theta\cos\theta
            + \tfrac23 m_p \ell^2\dot\theta^2
    """
    return sp.expand(
        cart_kinetic_energy() + pole_translational_kinetic_energy() + pole_rotational_kinetic_energy()
    )


def potential_energy() -> sp.Expr:
    r"""Gravitational potential energy (J), zero at the pivot's height: :math:`E_\mathrm{pot} = m_p g \ell\cos\theta`."""
    return m_p * g * pole_com_position()[1]


def lagrangian() -> sp.Expr:
    r"""The Lagrangian :math:`\mathcal L = E_\mathrm{kin} - E_\mathrm{pot}` (J) of cart and uniform rod."""
    return sp.expand(kinetic_energy() - potential_energy())


# --- Euler-Lagrange ---------------------------------------------------------
def total_time_derivative(expr) -> sp.Expr:
    r"""Total time derivative of an expression in the state symbols.

    By the chain rule, with :math:`q = (x, \theta)`:

    .. math::

        \frac{d}{dt} e(q, \dot q) = \sum_i \frac{\partial e}{\partial q_i}\dot q_i
                                 + \frac{\partial e}{\partial \dot q_i}\ddot q_i

    Parameters
    ----------
    expr : sympy expression
        In ``x, x_dot, theta, theta_dot`` (and parameters).

    Returns
    -------
    sympy expression
        In the same symbols and ``x_ddot, theta_ddot``.
    """
    expr = _as_sympy(expr, "expr")
    return sum(
        (sp.diff(expr, q) * qd + sp.diff(expr, qd) * qdd
         for q, qd, qdd in zip(_COORDS, _SPEEDS, _ACCELS)),
        sp.Integer(0),
    )


@functools.lru_cache(maxsize=None)
def euler_lagrange_equations() -> tuple:
    r"""The two Euler–Lagrange equations, as ``(sympy.Eq for x, sympy.Eq for theta)``.

    .. math::

        \frac{d}{dt}\frac{\partial L}{\partial \dot x} - \frac{\partial L}{\partial x} = F,
        \qquad
        \frac{d}{dt}\frac{\partial L}{\partial \dot \theta} - \frac{\partial L}{\partial \theta} = 0.

    The force is a generalised force on x only (D'Alembert's principle, as in
    report ``003``). The equations are linear in :math:`\ddot x, \ddot\theta`.
    """
    L = lagrangian()
    return tuple(
        sp.Eq(sp.expand(total_time_derivative(sp.diff(L, qd)) - sp.diff(L, q)), Q)
        for q, qd, Q in zip(_COORDS, _SPEEDS, _FORCES)
    )


def derive_equations_of_motion() -> tuple:
    """:func:`equations_of_motion`, derived now (sympy's solve and simplify), never read from a cache."""
    sol = sp.solve(euler_lagrange_equations(), _ACCELS, dict=True)
    if len(sol) != 1:  # pragma: no cover - the system is linear with a unique solution
        raise RuntimeError(f"expected one solution of the Euler-Lagrange equations, got {sol}")
    return tuple(sp.simplify(sol[0][a]) for a in _ACCELS)


def cache_dir() -> Path:
    """Where derived expressions are kept: ``$CARTPOLE_COURSE_CACHE``, else ``$XDG_CACHE_HOME/cartpole_course``
    (``~/.cache/cartpole_course``). Nothing breaks if it cannot be written: the result is then derived each time."""
    if os.environ.get("CARTPOLE_COURSE_CACHE"):
        return Path(os.environ["CARTPOLE_COURSE_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cartpole_course"


def _cache_file(name: str) -> Path:
    key = hashlib.sha256(Path(__file__).read_bytes() + sp.__version__.encode()).hexdigest()[:16]
    return cache_dir() / f"{name}-{key}.srepr"


def _read_cached(name: str):
    try:
        text = _cache_file(name).read_text(encoding="utf-8")
        value = tuple(sp.sympify(line, locals=vars(sp)) for line in text.splitlines())
    except (OSError, ValueError, TypeError, SyntaxError, sp.SympifyError):
        return None
    return value if len(value) == 2 else None


def _write_cached(name: str, exprs) -> None:
    path = _cache_file(name)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, encoding="utf-8") as f:
            f.write("\n".join(sp.srepr(e) for e in exprs))
        os.replace(f.name, path)  # atomic: a reader sees the whole file or none
    except OSError:
        pass


@functools.lru_cache(maxsize=None)
def equations_of_motion() -> tuple:
    r"""The accelerations solved from the Lagrangian, as ``(x_ddot, theta_ddot)``.

    Solving :func:`euler_lagrange_equations` for the accelerations gives

    .. math::

        \ddot x = \frac{4F + 4 m_p\ell\dot\theta^2\sin\theta - \tfrac32 m_p g\sin 2\theta}
                       {4m_c + m_p + 3m_p\sin^2\theta},
        \qquad
        \ddot\theta = \frac{3\left((m_c + m_p) g\sin\theta - F\cos\theta
                      - \tfrac12 m_p\ell\dot\theta^2\sin 2\theta\right)}
                      {\ell\,(4m_c + m_p + 3m_p\sin^2\theta)}.

    Returns
    -------
    tuple of two sympy expressions
        :math:`\ddot x` (m/s²) and :math:`\ddot\theta` (rad/s²), simplified:
        :func:`derive_equations_of_motion`'s result, read from :func:`cache_dir`
        when an earlier process derived it with this source and this sympy.
    """
    cached = _read_cached("equations_of_motion")
    if cached is not None:
        return cached
    derived = derive_equations_of_motion()
    _write_cached("equations_of_motion", derived)
    return derived


@functools.lru_cache(maxsize=None)
def gymnasium_closed_form() -> tuple:
    r"""Gymnasium's closed form of the accelerations, as ``(x_ddot, theta_ddot)``.

    The form of Barto, Sutton and Anderson (1983) that Gymnasium codes and the
    blog prints (seed ``000``, "Cart Pole Controllers"), with :math:`M = m_c + m_p`:

    .. math::

        \zeta = \frac{F + m_p\ell\dot\theta^2\sin\theta}{M},\qquad
        \ddot\theta = \frac{g\sin\theta - \zeta\cos\theta}
                      {\ell\left(\frac43 - \frac{m_p\cos^2\theta}{M}\right)},\qquad
        \ddot x = \zeta - \frac{m_p\ell\ddot\theta\cos\theta}{M}.

    Gymnasium calls :math:`\zeta` ``temp``. The expressions are left unsimplified.
    """
    M = m_c + m_p
    zeta = (F + m_p * ell * theta_dot**2 * sp.sin(theta)) / M
    thetaacc = (g * sp.sin(theta) - zeta * sp.cos(theta)) / (
        ell * (sp.Rational(4, 3) - m_p * sp.cos(theta) ** 2 / M)
    )
    xacc = zeta - m_p * ell * thetaacc * sp.cos(theta) / M
    return (xacc, thetaacc)


@functools.lru_cache(maxsize=None)
def difference_from_gymnasium() -> tuple:
    """``simplify(Lagrangian result - Gymnasium's closed form)`` for both accelerations.

    Returns
    -------
    tuple of two sympy expressions
        Both are ``0``: the closed form is the uniform rod's Lagrangian dynamics.
    """
    return tuple(
        sp.simplify(a - b) for a, b in zip(equations_of_motion(), gymnasium_closed_form())
    )


# --- the first-order system and its Jacobians -------------------------------
_FORMS = ("lagrangian", "gymnasium")


def _check_form(form):
    if form not in _FORMS:
        raise ValueError(f"form must be one of {_FORMS}, got {form!r}")


@functools.lru_cache(maxsize=None)
def state_derivative(form: str = "lagrangian") -> sp.ImmutableMatrix:
    r"""The first-order system :math:`\dot s = f(s, F)`, shape (4, 1).

    .. math:: f(s, F) = \begin{bmatrix} \dot x & \ddot x & \dot\theta & \ddot\theta \end{bmatrix}^\top

    Parameters
    ----------
    form : {"lagrangian", "gymnasium"}
        Take the accelerations from :func:`equations_of_motion` (simplified) or
        from :func:`gymnasium_closed_form`. They are equal.
    """
    _check_form(form)
    xacc, thetaacc = equations_of_motion() if form == "lagrangian" else gymnasium_closed_form()
    return sp.ImmutableMatrix([x_dot, xacc, theta_dot, thetaacc])


@functools.lru_cache(maxsize=None)
def jacobians(form: str = "lagrangian") -> tuple:
    r"""The Jacobians :math:`A = \partial f/\partial s` (4, 4) and :math:`B = \partial f/\partial F` (4, 1).

    These are :math:`J_s` and :math:`J_a` of the blog's linearisation
    (seed ``000``, "Cart Pole with Actuator Limits") at a general state; substitute a reference state (or
    use :func:`cartpole_course.linearize`) to get numbers.
    """
    f = state_derivative(form)
    return (sp.ImmutableMatrix(f.jacobian(STATE)), sp.ImmutableMatrix(f.jacobian([F])))


@functools.lru_cache(maxsize=None)
def upright_jacobians() -> tuple:
    r"""``(A, B)`` at the upright equilibrium s = 0, F = 0, simplified.

    .. math::

        A = \begin{bmatrix} 0 & 1 & 0 & 0\\ 0 & 0 & -\frac{3 m_p g}{4m_c + m_p} & 0\\
            0 & 0 & 0 & 1\\ 0 & 0 & \frac{3(m_c + m_p) g}{\ell(4m_c + m_p)} & 0\end{bmatrix},
        \qquad
        B = \begin{bmatrix} 0 \\ \frac{4}{4m_c + m_p} \\ 0 \\ -\frac{3}{\ell(4m_c + m_p)}\end{bmatrix}
    """
    at = {s: 0 for s in STATE}
    at[F] = 0
    A, B = jacobians()
    return (sp.ImmutableMatrix(sp.simplify(A.subs(at))), sp.ImmutableMatrix(sp.simplify(B.subs(at))))


def blog_upright_jacobians() -> tuple:
    r"""``(A, B)`` at upright, written as the blog prints them (seed ``000``).

    With :math:`M = m_c + m_p`:

    .. math::

        A_{2,3} = \frac{-m_p g}{\frac43 M - m_p},\quad
        A_{4,3} = \frac{M g}{\ell\left(\frac43 M - m_p\right)},\quad
        B_2 = \frac{\frac43}{\frac43 M - m_p},\quad
        B_4 = -\frac{1}{\ell\left(\frac43 M - m_p\right)}

    (1-based indices; the other entries are those of a double integrator).
    Compare with :func:`upright_jacobians`.
    """
    M = m_c + m_p
    d = sp.Rational(4, 3) * M - m_p
    A = sp.ImmutableMatrix([[0, 1, 0, 0], [0, 0, -m_p * g / d, 0],
                            [0, 0, 0, 1], [0, 0, M * g / (ell * d), 0]])
    B = sp.ImmutableMatrix([0, sp.Rational(4, 3) / d, 0, -1 / (ell * d)])
    return (A, B)


# --- numbers and LaTeX ------------------------------------------------------
def _as_sympy(expr, name):
    if isinstance(expr, (sp.Basic, sp.MatrixBase)):
        return expr
    if isinstance(expr, (int, float)) and not isinstance(expr, bool):
        return sp.sympify(expr)
    raise TypeError(f"{name} must be a sympy expression or matrix, got {type(expr).__name__}")


@functools.lru_cache(maxsize=None)
def _lambdified(expr):
    args = (*STATE, F, *PARAMETERS)
    if isinstance(expr, sp.MatrixBase):
        return expr.shape, [sp.lambdify(args, e, "numpy", cse=True) for e in expr]
    return None, sp.lambdify(args, expr, "numpy", cse=True)


def as_numpy_function(expr):
    """A numpy function ``fn(state, force=0.0, params=CartPoleParams())`` that evaluates ``expr``.

    The expression is lambdified once (numpy backend) and cached.

    Parameters
    ----------
    expr : sympy expression or matrix
        In the state symbols, ``F`` and the parameters ``g, m_c, m_p, ell``.

    Returns
    -------
    callable
        ``fn(state, force=0.0, params=CartPoleParams())`` with ``state`` of shape
        (..., 4) ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``,
        ``force`` (N) a scalar or of the batch shape. It returns an array of
        shape ``(...)`` for a scalar expression or ``(..., rows, cols)`` for a
        matrix.

    Examples
    --------
    >>> energy = as_numpy_function(kinetic_energy())
    >>> float(energy([0.0, 1.0, 0.0, 0.0]))  # (m_c + m_p) / 2
    0.55
    """
    expr = _as_sympy(expr, "expr")
    if isinstance(expr, sp.MatrixBase):
        expr = sp.ImmutableMatrix(expr)
    extra = expr.free_symbols - set(STATE) - {F} - set(PARAMETERS)
    if extra:
        raise ValueError(f"expr has symbols {sorted(map(str, extra))} that are not state, F or parameters")
    shape, fn = _lambdified(expr)

    def evaluate(state, force=0.0, params: CartPoleParams = CartPoleParams()):
        check_params(params)
        s = as_state(state)
        f = as_force(force, s.shape)
        args = (s[..., 0], s[..., 1], s[..., 2], s[..., 3], f,
                params.gravity, params.mass_cart, params.mass_pole, params.length)
        batch = s.shape[:-1]
        if shape is None:
            return np.broadcast_to(np.asarray(fn(*args), dtype=float), batch).copy()
        out = np.stack([np.broadcast_to(np.asarray(e(*args), dtype=float), batch) for e in fn], axis=-1)
        return out.reshape(batch + shape)

    return evaluate


def to_latex(expr) -> str:
    r"""LaTeX of a sympy expression, matrix or equation, with dots for time derivatives.

    ``x_dot`` prints as :math:`\dot{x}`, ``theta_ddot`` as :math:`\ddot{\theta}`.
    """
    expr = _as_sympy(expr, "expr")
    return sp.latex(expr, symbol_names=_LATEX_NAMES)


@functools.lru_cache(maxsize=None)
def latex_derivation() -> dict:
    """LaTeX strings of every step of the derivation, keyed by name.

    Keys: ``"moment_of_inertia"``, ``"com_position"``, ``"com_velocity"``,
    ``"cart_kinetic_energy"``, ``"pole_translational_kinetic_energy"``,
    ``"pole_rotational_kinetic_energy"``, ``"kinetic_energy"``,
    ``"potential_energy"``, ``"lagrangian"``, ``"euler_lagrange_x"``,
    ``"euler_lagrange_theta"``, ``"x_ddot"``, ``"theta_ddot"``,
    ``"gymnasium_x_ddot"``, ``"gymnasium_theta_ddot"``, ``"A_upright"``,
    ``"B_upright"``. Each is a right-hand side (or an equation) ready for a
    ``$$ ... $$`` block.
    """
    el_x, el_theta = euler_lagrange_equations()
    xacc, thetaacc = equations_of_motion()
    gx, gt = gymnasium_closed_form()
    A0, B0 = upright_jacobians()
    items = {
        "moment_of_inertia": pole_moment_of_inertia(),
        "com_position": pole_com_position(),
        "com_velocity": pole_com_velocity(),
        "cart_kinetic_energy": cart_kinetic_energy(),
        "pole_translational_kinetic_energy": pole_translational_kinetic_energy(),
        "pole_rotational_kinetic_energy": pole_rotational_kinetic_energy(),
        "kinetic_energy": kinetic_energy(),
        "potential_energy": potential_energy(),
        "lagrangian": lagrangian(),
        "euler_lagrange_x": el_x,
        "euler_lagrange_theta": el_theta,
        "x_ddot": xacc,
        "theta_ddot": thetaacc,
        "gymnasium_x_ddot": gx,
        "gymnasium_theta_ddot": gt,
        "A_upright": A0,
        "B_upright": B0,
    }
    return {k: to_latex(v) for k, v in items.items()}
