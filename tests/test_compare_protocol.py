"""Every contestant obeys the one protocol; wrong sizes give clear errors."""

import numpy as np
import pytest
import torch

from cartpole_course.compare import (ActionPolicy, Contestant, ForcePolicy, GainsPolicy, Needs, balance_trial,
                                     build_contestants, run)
from cartpole_course.rl import CartPoleTask, PolicyNetwork, load_policies, save_policies


@pytest.fixture(scope="module")
def landed():
    names = ["LQR", "clamped LQR", "MPC", "energy shaping", "search", "LQR on 3 forces", "LQR on 2 forces", "random"]
    return build_contestants(names=names)[0]


def test_every_contestant_obeys_the_protocol(landed):
    rng = np.random.default_rng(0)
    for c in landed:
        assert isinstance(c, Contestant) and c.family in ("model-based", "learned", "analysis", "floor")
        assert isinstance(c.needs, Needs)
        E = 3
        states = np.repeat(rng.uniform(-0.05, 0.05, (1, E, 4)), c.members, axis=0)
        c.reset(E)
        f = c.decide(states, rng.random(E), np.ones((c.members, E), dtype=bool))
        assert f.shape == (c.members, E) and f.dtype == np.float64 and np.all(np.isfinite(f)), c.name
        if not c.stochastic and c.name != "search":  # a decision depends on its own state only
            c.reset(1)
            one = c.decide(states[:, 1:2], rng.random(1), np.ones((c.members, 1), dtype=bool))
            np.testing.assert_array_equal(one[:, 0], f[:, 1], err_msg=c.name)


def test_a_contestant_alone_scores_as_in_company(landed):
    trial = balance_trial(8, bounds=(-0.2, 0.2), steps=120)
    together = {c.name: run(c, trial).lengths for c in landed if c.name != "search"}
    for c in landed:
        if c.name == "search":
            continue
        np.testing.assert_array_equal(run(c, trial.subset(slice(2, 5))).lengths, together[c.name][:, 2:5])


def test_a_policy_with_the_wrong_observation_size_is_refused(tmp_path):
    net = PolicyNetwork(5, 2, generator=torch.Generator().manual_seed(0))
    with pytest.raises(ValueError, match="expects observations of size 5, but its task .* gives size 4"):
        ActionPolicy(net, CartPoleTask())
    with pytest.raises(ValueError, match="has 2 actions but its task has 3 forces"):
        ActionPolicy(PolicyNetwork(4, 2), CartPoleTask(forces=(-10, 0, 10)))
    save_policies(None, tmp_path / "p.npz", limit_500=[net])
    with pytest.raises(ValueError, match="obs_dim = 5, but 4 was asked for"):
        load_policies(tmp_path / "p.npz", "limit_500", obs_dim=4)


def test_adaptors_check_their_inputs():
    with pytest.raises(TypeError, match="fn must be callable"):
        ForcePolicy(3.0)
    with pytest.raises(ValueError, match="gains must be finite with shape"):
        GainsPolicy(np.zeros((2, 3)))
    with pytest.raises(TypeError, match="task must be a CartPoleTask"):
        ActionPolicy(PolicyNetwork(4, 2), "CartPole-v1")
    with pytest.raises(ValueError, match="states must have shape"):
        GainsPolicy(np.ones(4)).decide(np.zeros((3, 4)), np.zeros(3), np.ones((1, 3), bool))
    with pytest.raises(ValueError, match="observe the state only"):
        ActionPolicy(PolicyNetwork(6, 2), CartPoleTask(reward="slide"))


def test_gains_policy_is_the_linear_policy():
    from cartpole_course import linear_policy

    K = np.array([[1.0, 2.0, 30.0, 5.0], [0.5, 1.0, 20.0, 3.0]])
    s = np.random.default_rng(1).normal(size=(2, 6, 4))
    f = GainsPolicy(K).decide(s, np.zeros(6), np.ones((2, 6), bool))
    for m in range(2):
        np.testing.assert_array_equal(f[m], linear_policy(K[m])(s[m]))
