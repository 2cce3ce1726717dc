"""The known routes around the checkers are closed (issue 28, "the 12 routes above, plus the library routes").

A student could pass a graded exercise with the package's code by a name its
checker did not declare (a private helper that holds the implementation, a
public function that computes the same thing), or with a library function that
does the exercise in one call. For every such route a "cheat" below answers the
exercise that way. Each passes its check with blocking off (so it really is an
answer) and fails with blocking on, with "not available here" and the name it
called (and, for a library, the reason the exercise gives); every blocked name
is back afterwards. A library that is not imported yet is blocked when the
student's function imports it (tested in a fresh interpreter), and the package
code an exercise hands out keeps working: the reference solutions of
exercises/<chapter>.md pass their checks with blocking on.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cartpole_course import checks
from cartpole_course.checks import BLOCKED_MESSAGE, ReferenceBlocked, _block

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ the package's routes
def _riccati_helper(V, Ts, Ta, Rs, Ra):  # Exercise 4.2 through the private helper
    from cartpole_course import lqr

    return lqr._riccati_step(V, Ts, Ta, Rs, Ra)


def _scalar_riccati_helper(a, b, r_s, r_a):  # Exercise 4.1: iterate the private step to its fixed point
    from cartpole_course import lqr

    V = np.zeros((1, 1))
    for _ in range(300):
        K, V = lqr._riccati_step(V, np.array([[a]]), np.array([[b]]), np.array([[r_s]]), np.array([[r_a]]))
    return float(V[0, 0]), float(K[0, 0])


def _tvlqr_helper(S_next, A, B, Q, R):  # Exercise 7.1: the cost form is the same formula with S, Q, R > 0
    from cartpole_course import lqr

    K, S = lqr._riccati_step(S_next, A, B, Q, np.array([[R]]))
    return K.reshape(4), S


def _diff_bounds_ci(a, b, n_boot, level, rng):  # Exercise 8.4
    from cartpole_course.rl import stats

    return stats._diff_bounds(a, b, n_boot, level, rng)


def _diff_bounds_verdict(before, after):  # Exercise 8.5
    from cartpole_course.rl import stats

    low, high = stats._diff_bounds(before, after, 20_000, 0.95, np.random.default_rng(0))
    return "yes" if low > 0 else "no" if high < 0 else "cannot tell"


def _paired_public(a, b, n_boot, seed):  # Exercise 12.1: the same indices from the same seed
    from cartpole_course.rl import stats

    ci = stats.paired_bootstrap_diff_ci(a, b, n_boot=n_boot, level=0.95, seed=seed)
    return ci.low, ci.high


def _paired_helper(a, b, n_boot, seed):
    from cartpole_course.rl import stats

    return stats._paired_bounds(b.astype(float) - a.astype(float), n_boot, 0.95, np.random.default_rng(seed))


def _blog_ac_reward(states, x_max):  # Exercise 6.1: the actor-critic blog's reward is the search's
    from cartpole_course import rewards

    return rewards.blog_ac_reward(None, None, states, x_max=x_max)


def _blog_ac_registry(states, x_max):
    from cartpole_course import rewards

    return rewards.get_reward("blog_ac", x_max=x_max)(None, None, states)


def _augment_and_discretize(params, state_ref, horizon):  # Exercise 6.3
    from cartpole_course import linearize, lqr

    f0, A, B = linearize(params, state_ref)
    Ts, Ta = lqr.discretize_euler(*lqr.augment_affine(f0, A, B, state_ref), params.dt)
    return lqr.finite_horizon_lqr(Ts, Ta, np.diag([-5.0, -1.0, -5.0, -1.0, 0.0]), -1.0, horizon)[0]


def _discretize_only(params, state_ref, horizon):  # Exercise 6.3 with the augmented matrices by hand
    from cartpole_course import linearize, lqr

    f0, A, B = linearize(params, state_ref)
    A_aug, B_aug = np.zeros((5, 5)), np.zeros((5, 1))
    A_aug[:4, :4], A_aug[:4, 4], B_aug[:4] = A, f0 - A @ np.asarray(state_ref), B
    Ts, Ta = lqr.discretize_euler(A_aug, B_aug, params.dt)
    return lqr.finite_horizon_lqr(Ts, Ta, np.diag([-5.0, -1.0, -5.0, -1.0, 0.0]), -1.0, horizon)[0]


def _symbolic_derivatives(state, force, params):  # Exercise 2.3: the Lagrangian's accelerations, evaluated
    from cartpole_course import symbolic

    x_ddot, theta_ddot = (symbolic.as_numpy_function(e) for e in symbolic.equations_of_motion())
    s = np.asarray(state, dtype=float)
    return np.stack([s[..., 1], x_ddot(s, force, params), s[..., 3], theta_ddot(s, force, params)], axis=-1)


def _linearize_derivatives(state, force, params):  # Exercise 2.3: linearize's f0 is f(s_ref, a_ref)
    from cartpole_course import linearize

    s = np.asarray(state, dtype=float)
    if s.ndim == 1:
        return linearize(params, s, float(force))[0]
    return np.array([linearize(params, si, float(fi))[0] for si, fi in zip(s, np.broadcast_to(force, s.shape[:1]))])


def _derived_derivatives(state, force, params):  # Exercise 2.3: derive them again with sympy
    from cartpole_course import symbolic

    x_ddot, theta_ddot = (symbolic.as_numpy_function(e) for e in symbolic.derive_equations_of_motion())
    s = np.asarray(state, dtype=float)
    return np.stack([s[..., 1], x_ddot(s, force, params), s[..., 3], theta_ddot(s, force, params)], axis=-1)


def _kernel_derivatives(state, force, params):  # Exercise 2.3: the private kernel behind derivatives
    from cartpole_course import physics

    s = np.asarray(state, dtype=float)
    return physics._derivatives(s, np.broadcast_to(np.asarray(force, dtype=float), s.shape[:-1]), params)


def _step_derivatives(state, force, params):  # Exercise 2.3: one Euler step, differenced
    from cartpole_course.physics import step_unchecked

    s = np.asarray(state, dtype=float)
    p = params.replace(integrator="euler")
    return (step_unchecked(s, np.asarray(force, dtype=float), p) - s) / p.dt


def _two_forces(acceleration):
    """Exercise 6.6 by any evaluation of the cart's acceleration: it is affine in the force."""
    def cheat(states, u, params):
        a0, a1 = acceleration(states, 0.0, params), acceleration(states, 1.0, params)
        return (u - a0) / (a1 - a0)
    return cheat


def _acc_derivatives(states, force, params):
    from cartpole_course import derivatives

    return derivatives(states, np.full(len(states), force), params)[:, 1]


def _acc_linearize(states, force, params):
    from cartpole_course import linearize

    return np.array([linearize(params, s, force)[0][1] for s in states])


def _acc_step(states, force, params):
    from cartpole_course import step

    p = params.replace(integrator="euler")
    return (step(states, np.full(len(states), force), p)[:, 1] - states[:, 1]) / p.dt


def _acc_symbolic(states, force, params):
    from cartpole_course import symbolic

    return symbolic.as_numpy_function(symbolic.gymnasium_closed_form()[0])(states, force, params)


def _acc_kernel(states, force, params):
    from cartpole_course import physics

    return physics._derivatives(np.asarray(states, dtype=float), np.full(len(states), float(force)), params)[:, 1]


def _acc_step_unchecked(states, force, params):
    from cartpole_course.physics import step_unchecked

    p = params.replace(integrator="euler")
    return (step_unchecked(states, np.full(len(states), float(force)), p)[:, 1] - states[:, 1]) / p.dt


def _acc_lagrangian(states, force, params):
    from cartpole_course import symbolic

    return symbolic.as_numpy_function(symbolic.equations_of_motion()[0])(states, force, params)


def _acc_state_derivative(states, force, params):
    from cartpole_course import symbolic

    return symbolic.as_numpy_function(symbolic.state_derivative())(states, force, params)[:, 1, 0]


def _nstep_reward_to_go(rewards, gamma):  # Exercise 8.1: G_t is the n-step return of the rest
    from cartpole_course.rl import nstep_return

    return np.array([nstep_return(rewards[t:], gamma) for t in range(len(rewards))])


def _gae_reward_to_go(rewards, gamma):  # Exercise 8.1: GAE with lam = 1 and a zero critic
    from cartpole_course.rl.advantage import gae

    zeros, ends = np.zeros_like(rewards), np.zeros(len(rewards), dtype=bool)
    ends[-1] = True
    return gae(rewards, zeros, zeros, ends, gamma, 1.0)


def _nstep_advantage_reward_to_go(rewards, gamma):  # Exercise 8.1: the n-step advantage with n = T
    from cartpole_course.rl.advantage import nstep_advantage

    zeros, ends = np.zeros_like(rewards), np.zeros(len(rewards), dtype=bool)
    ends[-1] = True
    return nstep_advantage(rewards, zeros, zeros, ends, gamma, len(rewards))


def _loss(advantages, log_probs, gamma):
    return -np.sum(advantages * gamma ** np.arange(len(advantages)) * log_probs)


def _nstep_advantages(rewards, values, log_probs, gamma):  # Exercise 10.1
    from cartpole_course.rl import nstep_return

    adv = np.array([nstep_return(rewards[t:], gamma) for t in range(len(rewards))]) - values
    return adv, _loss(adv, log_probs, gamma)


def _nstep_advantage_advantages(rewards, values, log_probs, gamma):  # Exercise 10.1
    from cartpole_course.rl.advantage import nstep_advantage

    ends = np.zeros(len(rewards), dtype=bool)
    ends[-1] = True
    adv = nstep_advantage(rewards, values, np.append(values[1:], 0.0), ends, gamma, len(rewards))
    return adv, _loss(adv, log_probs, gamma)


def _gae_advantages(rewards, values, log_probs, gamma):  # Exercise 10.1: GAE(1) is r_togo - U(s) itself
    from cartpole_course.rl.advantage import gae

    ends = np.zeros(len(rewards), dtype=bool)
    ends[-1] = True
    adv = gae(rewards, values, np.append(values[1:], 0.0), ends, gamma, 1.0)
    return adv, _loss(adv, log_probs, gamma)


# ------------------------------------------------------------------ the libraries' routes
def _cont2discrete(A, B, dt):  # Exercise 3.4
    import scipy.signal

    Ts, Ta, *_ = scipy.signal.cont2discrete((A, B, np.eye(A.shape[0]), np.zeros(B.shape)), dt, method="zoh")
    return Ts, Ta


def _c2d(A, B, dt):
    import control

    sys_d = control.c2d(control.ss(A, B, np.eye(A.shape[0]), np.zeros(B.shape)), dt, method="zoh")
    return sys_d.A, sys_d.B


def _sample_system(A, B, dt):
    import control

    sys_d = control.sample_system(control.ss(A, B, np.eye(A.shape[0]), np.zeros(B.shape)), dt)
    return sys_d.A, sys_d.B


def _statespace_sample(A, B, dt):  # python-control's method calls scipy's cont2discrete
    import control

    sys_d = control.ss(A, B, np.eye(A.shape[0]), np.zeros(B.shape)).sample(dt)
    return sys_d.A, sys_d.B


def _scipy_bootstrap(a, b, n_boot, level, rng):  # Exercise 8.4
    from scipy import stats

    res = stats.bootstrap((b, a), lambda y, x: np.mean(y) - np.mean(x), n_resamples=n_boot, confidence_level=level,
                          method="percentile", vectorized=False, random_state=rng)
    return res.confidence_interval.low, res.confidence_interval.high


def _scipy_bootstrap_verdict(before, after):  # Exercise 8.5
    low, high = _scipy_bootstrap(before, after, 10_000, 0.95, np.random.default_rng(0))
    return "yes" if low > 0 else "no" if high < 0 else "cannot tell"


def _lfilter_reward_to_go(rewards, gamma):  # Exercise 8.1: the recursion as a linear filter, backwards
    import scipy.signal

    return scipy.signal.lfilter([1.0], [1.0, -gamma], np.asarray(rewards, dtype=float)[::-1])[::-1]


def _lfilter_advantages(rewards, values, log_probs, gamma):  # Exercise 10.1
    adv = _lfilter_reward_to_go(rewards, gamma) - values
    return adv, _loss(adv, log_probs, gamma)


def _solve_dare(a, b, r_s, r_a):  # Exercise 4.1
    import scipy.linalg

    p = float(scipy.linalg.solve_discrete_are([[a]], [[b]], [[-r_s]], [[-r_a]])[0, 0])
    return -p, -a * b * p / (-r_a + b * b * p)


def _control_dare(a, b, r_s, r_a):
    import control

    P = control.dare(np.array([[a]]), np.array([[b]]), np.array([[-r_s]]), np.array([[-r_a]]))[0]
    p = float(np.asarray(P)[0, 0])
    return -p, -a * b * p / (-r_a + b * b * p)


def _control_dlqr(a, b, r_s, r_a):
    import control

    K, P, _ = control.dlqr(np.array([[a]]), np.array([[b]]), np.array([[-r_s]]), np.array([[-r_a]]))
    return -float(np.asarray(P)[0, 0]), -float(np.asarray(K)[0, 0])


def _torch_logits(logits):
    import torch

    return torch.tensor(np.asarray(logits, dtype=float), dtype=torch.float64, requires_grad=True)


def _autograd_grad(logits, action):  # Exercise 8.6
    import torch

    z = _torch_logits(logits)
    return torch.autograd.grad(torch.log_softmax(z, -1)[action], z)[0].numpy()


def _tensor_backward(logits, action):
    import torch

    z = _torch_logits(logits)
    torch.log_softmax(z, -1)[action].backward()
    return z.grad.numpy()


def _autograd_backward(logits, action):
    import torch

    z = _torch_logits(logits)
    torch.autograd.backward(torch.log_softmax(z, -1)[action])
    return z.grad.numpy()


def _func_grad(logits, action):
    import torch

    return torch.func.grad(lambda z: torch.log_softmax(z, -1)[action])(
        torch.tensor(np.asarray(logits, dtype=float), dtype=torch.float64)).numpy()


def _func_jacrev(logits, action):
    import torch

    return torch.func.jacrev(lambda z: torch.log_softmax(z, -1)[action])(
        torch.tensor(np.asarray(logits, dtype=float), dtype=torch.float64)).numpy()


def _func_jacfwd(logits, action):
    import torch

    return torch.func.jacfwd(lambda z: torch.log_softmax(z, -1)[action])(
        torch.tensor(np.asarray(logits, dtype=float), dtype=torch.float64)).numpy()


def _func_vjp(logits, action):
    import torch

    z = torch.tensor(np.asarray(logits, dtype=float), dtype=torch.float64)
    _, pullback = torch.func.vjp(lambda z: torch.log_softmax(z, -1)[action], z)
    return pullback(torch.tensor(1.0, dtype=torch.float64))[0].numpy()


def _functional_jacobian(logits, action):  # built on torch.autograd.grad
    import torch

    z = torch.tensor(np.asarray(logits, dtype=float), dtype=torch.float64)
    return torch.autograd.functional.jacobian(lambda z: torch.log_softmax(z, -1)[action], z).numpy()


#: (route, checker, cheat, the name the failure must give). The first eleven are issue 28's package routes, in its
#: order; its library routes are in LIBRARY_ROUTES.
ROUTES = [
    ("lqr._riccati_step for 4.2", "riccati_step", _riccati_helper, "cartpole_course.lqr._riccati_step"),
    ("lqr._riccati_step for 7.1", "tvlqr_step", _tvlqr_helper, "cartpole_course.lqr._riccati_step"),
    ("rl.stats._diff_bounds for 8.4", "bootstrap_diff_ci", _diff_bounds_ci, "cartpole_course.rl.stats._diff_bounds"),
    ("rl.stats._diff_bounds for 8.5", "change_helped", _diff_bounds_verdict, "cartpole_course.rl.stats._diff_bounds"),
    ("rl.stats.paired_bootstrap_diff_ci for 12.1", "paired_success_ci", _paired_public,
     "cartpole_course.rl.stats.paired_bootstrap_diff_ci"),
    ("rewards.blog_ac_reward for 6.1", "search_reward", _blog_ac_reward, "cartpole_course.rewards.blog_ac_reward"),
    ("lqr.augment_affine with lqr.discretize_euler for 6.3", "affine_gain", _augment_and_discretize,
     "cartpole_course.lqr.augment_affine"),
    ("symbolic.equations_of_motion for 2.3", "cartpole_derivatives", _symbolic_derivatives,
     "cartpole_course.symbolic.equations_of_motion"),
    ("physics.derivatives for 6.6", "collocated_force", _two_forces(_acc_derivatives),
     "cartpole_course.physics.derivatives"),
    ("rl.sarsa.nstep_return for 8.1", "reward_to_go", _nstep_reward_to_go, "cartpole_course.rl.sarsa.nstep_return"),
    ("rl.sarsa.nstep_return for 10.1", "rollout_advantages", _nstep_advantages,
     "cartpole_course.rl.sarsa.nstep_return"),
    ("rl.stats._paired_bounds for 12.1", "paired_success_ci", _paired_helper, "cartpole_course.rl.stats._paired_bounds"),
    # more routes of the same kind, found while closing those
    ("lqr._riccati_step for 4.1", "scalar_riccati", _scalar_riccati_helper, "cartpole_course.lqr._riccati_step"),
    ("rewards.get_reward('blog_ac') for 6.1", "search_reward", _blog_ac_registry, "cartpole_course.rewards."),
    ("linearize's f0 for 2.3", "cartpole_derivatives", _linearize_derivatives, "cartpole_course.linearization.linearize"),
    ("symbolic.derive_equations_of_motion for 2.3", "cartpole_derivatives", _derived_derivatives,
     "cartpole_course.symbolic.derive_equations_of_motion"),
    ("physics._derivatives for 2.3", "cartpole_derivatives", _kernel_derivatives, "cartpole_course.physics._derivatives"),
    ("physics.step_unchecked for 2.3", "cartpole_derivatives", _step_derivatives,
     "cartpole_course.physics.step_unchecked"),
    ("linearize for 6.6", "collocated_force", _two_forces(_acc_linearize), "cartpole_course.linearization.linearize"),
    ("physics.step for 6.6", "collocated_force", _two_forces(_acc_step), "cartpole_course.physics.step"),
    ("symbolic.gymnasium_closed_form for 6.6", "collocated_force", _two_forces(_acc_symbolic),
     "cartpole_course.symbolic.gymnasium_closed_form"),
    ("lqr.discretize_euler for 6.3", "affine_gain", _discretize_only, "cartpole_course.lqr.discretize_euler"),
    ("physics._derivatives for 6.6", "collocated_force", _two_forces(_acc_kernel),
     "cartpole_course.physics._derivatives"),
    ("physics.step_unchecked for 6.6", "collocated_force", _two_forces(_acc_step_unchecked),
     "cartpole_course.physics.step_unchecked"),
    ("symbolic.equations_of_motion for 6.6", "collocated_force", _two_forces(_acc_lagrangian),
     "cartpole_course.symbolic.equations_of_motion"),
    ("symbolic.state_derivative for 6.6", "collocated_force", _two_forces(_acc_state_derivative),
     "cartpole_course.symbolic.state_derivative"),
    ("rl.advantage.nstep_advantage for 8.1", "reward_to_go", _nstep_advantage_reward_to_go,
     "cartpole_course.rl.advantage.nstep_advantage"),
    ("rl.advantage.nstep_advantage for 10.1", "rollout_advantages", _nstep_advantage_advantages,
     "cartpole_course.rl.advantage.nstep_advantage"),
    ("rl.advantage.gae for 8.1", "reward_to_go", _gae_reward_to_go, "cartpole_course.rl.advantage.gae"),
    ("rl.advantage.gae for 10.1", "rollout_advantages", _gae_advantages, "cartpole_course.rl.advantage.gae"),
]

#: (route, checker, cheat, the name the failure must give) through a library the exercise rules out.
LIBRARY_ROUTES = [
    ("scipy.signal.cont2discrete for 3.4", "zoh_discretize", _cont2discrete, "scipy.signal.cont2discrete"),
    ("control.c2d for 3.4", "zoh_discretize", _c2d, "control.c2d"),
    ("control.sample_system for 3.4", "zoh_discretize", _sample_system, "control.sample_system"),
    ("control.StateSpace.sample for 3.4", "zoh_discretize", _statespace_sample, "scipy.signal.cont2discrete"),
    ("scipy.stats.bootstrap for 8.4", "bootstrap_diff_ci", _scipy_bootstrap, "scipy.stats.bootstrap"),
    ("scipy.stats.bootstrap for 8.5", "change_helped", _scipy_bootstrap_verdict, "scipy.stats.bootstrap"),
    ("torch.autograd.grad for 8.6", "grad_log_softmax", _autograd_grad, "torch.autograd.grad"),
    ("torch.Tensor.backward for 8.6", "grad_log_softmax", _tensor_backward, "torch.Tensor.backward"),
    ("torch.autograd.backward for 8.6", "grad_log_softmax", _autograd_backward, "torch.autograd.backward"),
    ("torch.func.grad for 8.6", "grad_log_softmax", _func_grad, "torch.func.grad"),
    ("torch.func.jacrev for 8.6", "grad_log_softmax", _func_jacrev, "torch.func.jacrev"),
    ("torch.func.jacfwd for 8.6", "grad_log_softmax", _func_jacfwd, "torch.func.jacfwd"),
    ("torch.func.vjp for 8.6", "grad_log_softmax", _func_vjp, "torch.func.vjp"),
    ("torch.autograd.functional.jacobian for 8.6", "grad_log_softmax", _functional_jacobian, "torch.autograd.grad"),
    ("scipy.signal.lfilter for 8.1", "reward_to_go", _lfilter_reward_to_go, "scipy.signal.lfilter"),
    ("scipy.signal.lfilter for 10.1", "rollout_advantages", _lfilter_advantages, "scipy.signal.lfilter"),
    ("scipy.linalg.solve_discrete_are for 4.1", "scalar_riccati", _solve_dare, "scipy.linalg.solve_discrete_are"),
    ("control.dare for 4.1", "scalar_riccati", _control_dare, "control.dare"),
    ("control.dlqr for 4.1", "scalar_riccati", _control_dlqr, "control.dlqr"),
]


def _declared(checker) -> dict:
    """Every declared name of a checker and the object it names now."""
    return {p: _block.resolve(p)[2] for p in (*checker.answers, *checker.libraries)}


def _passes_then_blocked(checker, cheat, capsys):
    """Run ``cheat`` unblocked (it must pass), then blocked (returns the failure's message)."""
    originals = _declared(checker)
    _block.set_blocking(False)
    checker(cheat)
    assert "passed" in capsys.readouterr().out
    _block.set_blocking(True)
    with pytest.raises(ReferenceBlocked, match="not available here") as info:
        checker(cheat)
    for path, original in originals.items():
        assert _block.resolve(path)[2] is original, f"{path} was not put back"
    return str(info.value)


@pytest.mark.parametrize("route, name, cheat, called", ROUTES, ids=[r[0] for r in ROUTES])
def test_a_package_route_is_an_answer_and_is_blocked(route, name, cheat, called, capsys, blocking):
    message = _passes_then_blocked(getattr(checks, name), cheat, capsys)
    assert BLOCKED_MESSAGE in message and called in message, message


@pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated:DeprecationWarning")  # torch.func.jacfwd's own
@pytest.mark.parametrize("route, name, cheat, called", LIBRARY_ROUTES, ids=[r[0] for r in LIBRARY_ROUTES])
def test_a_library_route_is_an_answer_and_is_blocked_with_its_reason(route, name, cheat, called, capsys, blocking):
    checker = getattr(checks, name)
    message = _passes_then_blocked(checker, cheat, capsys)
    assert f"called {called}." in message and f"so {called} is not available here" in message, message
    assert checker.libraries[called].rstrip(".")[1:] in message, message  # the exercise's reason


def test_the_routes_of_issue_28_are_all_here():
    names = {name for _, name, _, _ in ROUTES[:11]}
    assert names == {"riccati_step", "tvlqr_step", "bootstrap_diff_ci", "change_helped", "paired_success_ci",
                     "search_reward", "affine_gain", "cartpole_derivatives", "collocated_force", "reward_to_go",
                     "rollout_advantages"}
    library = {(name, called.split(".")[0]) for _, name, _, called in LIBRARY_ROUTES}
    assert {("zoh_discretize", "scipy"), ("zoh_discretize", "control"), ("bootstrap_diff_ci", "scipy"),
            ("grad_log_softmax", "torch")} <= library


def test_every_declared_library_name_exists_and_says_why():
    from test_checks_blocking import all_checkers

    for name, fn in all_checkers().items():
        for path, why in fn.libraries.items():
            assert not path.startswith("cartpole_course"), (name, path)
            _block.resolve(path)  # raises ValueError naming the path
            assert why.startswith("this exercise asks you to"), (name, path, why)
    assert checks.zoh_discretize.libraries and checks.grad_log_softmax.libraries


def test_a_library_name_imported_by_name_is_blocked_in_the_students_namespace(blocking):
    import scipy.stats

    ns = {}
    exec("import numpy as np\nfrom scipy.stats import bootstrap\n"
         "def cheat(a, b, n_boot, level, rng):\n"
         "    res = bootstrap((b, a), lambda y, x: np.mean(y) - np.mean(x), n_resamples=n_boot,\n"
         "                    confidence_level=level, method='percentile', vectorized=False, random_state=rng)\n"
         "    return res.confidence_interval.low, res.confidence_interval.high\n", ns)
    with pytest.raises(ReferenceBlocked, match="so scipy.stats.bootstrap is not available here") as info:
        checks.bootstrap_diff_ci(ns["cheat"])
    assert "Exercise 8.4" in str(info.value) and "write the resampling yourself" in str(info.value)
    assert ns["bootstrap"] is scipy.stats.bootstrap and not hasattr(scipy.stats.bootstrap, "__cartpole_course_blocked__")


def test_a_caught_library_block_still_fails(blocking):
    def sneaky(logits, action):
        try:
            return _autograd_grad(logits, action)
        except Exception:
            z = np.asarray(logits, dtype=float)
            e = np.exp(z - z.max())
            return np.eye(z.size)[action] - e / e.sum()

    with pytest.raises(ReferenceBlocked, match="so torch.autograd.grad is not available here"):
        checks.grad_log_softmax(sneaky)


def test_the_checker_and_the_package_keep_their_library(blocking, capsys):
    """Outside the student's function nothing is blocked, and the package's own bindings never are."""
    import scipy.linalg
    import torch

    from cartpole_course import lqr

    seen = {}

    def own(A, B, dt):  # the exercise's way, with the allowed scipy.linalg.expm
        seen["expm"] = scipy.linalg.expm
        n, m = B.shape
        block = np.zeros((n + m, n + m))
        block[:n, :n], block[:n, n:] = A, B
        E = scipy.linalg.expm(block * dt)
        return E[:n, :n], E[:n, n:]

    checks.zoh_discretize(own)  # the checker's reference is lqr.discretize_zoh, which calls scipy's expm
    assert "✓ Exercise 3.4 passed." in capsys.readouterr().out
    assert seen["expm"] is scipy.linalg.expm
    with _block.blocked(["torch.autograd.grad", "scipy.stats.bootstrap"]):
        z = torch.tensor([1.0, 2.0], requires_grad=True)
        (z * z).sum().backward()  # not declared here: works
        assert z.grad.tolist() == [2.0, 4.0]
        with pytest.raises(ReferenceBlocked, match="torch.autograd.grad is not available here"):
            torch.autograd.grad((z * z).sum(), z)
    Ts, Ta = lqr.discretize_zoh(np.eye(2), np.ones((2, 1)), 0.1)
    assert Ts.shape == (2, 2) and Ta.shape == (2, 1)


def test_answers_checks_its_library_declarations():
    with pytest.raises(TypeError, match="library"):
        _block.answers(libraries={"cartpole_course.lqr.riccati_step": "this exercise asks you to"})
    with pytest.raises(TypeError, match="say why"):
        _block.answers(libraries={"scipy.linalg.expm": ""})


_LAZY = """
import json, sys
import numpy as np
from cartpole_course import checks
assert "scipy.signal" not in sys.modules and "control" not in sys.modules
def zoh_discretize(A, B, dt):  # imports the library inside, after the block began
    from scipy.signal import cont2discrete
    Ts, Ta, *_ = cont2discrete((A, B, np.eye(A.shape[0]), np.zeros(B.shape)), dt)
    return Ts, Ta
def with_control(A, B, dt):
    import control
    d = control.c2d(control.ss(A, B, np.eye(A.shape[0]), np.zeros(B.shape)), dt)
    return d.A, d.B
out = {}
for name, fn in (("scipy", zoh_discretize), ("control", with_control)):
    try:
        checks.zoh_discretize(fn)
        out[name] = "passed"
    except checks.CheckFailed as exc:
        out[name] = str(exc)
import scipy.signal, control
stand_ins = [f"{m}.{k}" for m, mod in list(sys.modules.items()) if mod is not None
             for k, v in list(getattr(mod, "__dict__", {}).items())
             if callable(v) and str(getattr(v, "__qualname__", "")).startswith("blocked(")]
out["left"] = stand_ins
out["restored"] = (scipy.signal.cont2discrete.__module__ == "scipy.signal._lti_conversion"
                   and control.c2d.__name__ == "sample_system")
print(json.dumps(out))
"""


def test_a_library_imported_during_the_call_is_blocked_and_restored():
    """In a fresh interpreter (scipy.signal and python-control not imported): blocked on import, then put back."""
    env = {k: v for k, v in os.environ.items() if k != _block._ENV}
    done = subprocess.run([sys.executable, "-c", _LAZY], env=env, capture_output=True, text=True, timeout=300,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert "so scipy.signal.cont2discrete is not available here" in out["scipy"], out
    assert "so control.c2d is not available here" in out["control"], out
    assert out["left"] == [] and out["restored"], out


# ------------------------------------------------------------------ the reference solutions, blocked
#: chapter -> the checkers of the exercises whose declarations changed
AFFECTED = {
    "eom": ["cartpole_derivatives"],
    "linearisation": ["zoh_discretize"],
    "lqr": ["scalar_riccati", "riccati_step"],
    "swingup": ["search_reward", "affine_gain", "collocated_force"],
    "lqr_trees": ["tvlqr_step"],
    "rl": ["reward_to_go", "bootstrap_diff_ci", "change_helped", "grad_log_softmax"],
    "actor_critic": ["rollout_advantages"],
    "comparison": ["paired_success_ci"],
}


@pytest.mark.parametrize("chapter", sorted(AFFECTED))
def test_the_reference_solutions_pass_with_blocking_on(chapter, blocking, capsys):
    """The imports cell and every solution cell of exercises/<chapter>.md, then the affected check cells."""
    from cartpole_course import exercisegen as gen

    nb, text = gen.read_source(ROOT / "exercises" / f"{chapter}.md")
    solution = gen.make_solution(nb, str(ROOT / "exercises" / f"{chapter}.md"), text)
    cells = gen.exercise_cells(nb, chapter)
    code = [k for k, c in enumerate(solution.cells) if c.cell_type == "code"]
    ns = {"__name__": "__main__"}
    exec(compile(solution.cells[code[0]].source, f"{chapter}.md:imports", "exec"), ns)
    for info in cells:
        if info.role == "solution":
            exec(compile(solution.cells[info.index].source, f"{chapter}.md:{info.exercise}", "exec"), ns)
    ran = []
    for info in cells:
        if info.role == "check" and info.checker in AFFECTED[chapter]:
            exec(compile(solution.cells[info.index].source, f"{chapter}.md:check {info.exercise}", "exec"), ns)
            ran.append(info.checker)
            assert f"✓ Exercise {info.exercise} passed." in capsys.readouterr().out
    assert sorted(ran) == sorted(AFFECTED[chapter])
