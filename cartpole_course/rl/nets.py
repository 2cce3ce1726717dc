"""What the learners share: the networks, their building blocks, action sampling and the network registry.

Below every algorithm file (``reinforce``, ``actor_critic``, ``one_step_ac``, ...), which import their
networks from here and read top to bottom: config, network, loop.

* :func:`linear`, :func:`mlp`, :func:`init_layer`, :data:`ACTIVATIONS`: layers written elementwise, so
  that one network and a stack of them (:func:`stacked_linear`) round alike;
* :class:`PolicyNetwork`: the categorical policy of REINFORCE (report 002's 12 hidden units), and
  :class:`StackedPolicy`, S of them with stacked weights;
* :func:`sample_actions`: a categorical draw by inverse CDF from given uniforms (common random numbers);
* :func:`register_network`: the classes :func:`cartpole_course.rl.load_policy` can rebuild.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from .._validate import positive_int

__all__ = ["ACTIVATIONS", "PolicyNetwork", "StackedPolicy", "check_obs_size", "init_layer", "linear", "mlp",
           "register_network", "registered_networks", "sample_actions", "stacked_linear"]

_NETWORKS: dict = {}


def register_network(cls):
    """Class decorator: let :func:`load_policy` rebuild networks of this class (``cls(**spec)``)."""
    if not callable(getattr(cls, "spec", None)):
        raise TypeError(f"{cls.__name__} needs a spec() method to be saved and loaded")
    _NETWORKS[cls.__name__] = cls
    return cls


def registered_networks() -> dict:
    """The registered network classes, by name (those of the modules imported so far)."""
    return _NETWORKS


def sample_actions(probs, u) -> np.ndarray:
    """Categorical sample by inverse CDF: the first action whose cumulative probability exceeds ``u``.

    Parameters
    ----------
    probs : ndarray, shape (..., n)
        Action probabilities.
    u : ndarray, shape (...)
        Uniform [0, 1) numbers, one per sample.

    Returns
    -------
    ndarray of int64, shape (...)
    """
    cdf = np.cumsum(probs, axis=-1)
    return (cdf[..., :-1] <= np.asarray(u)[..., None]).sum(axis=-1).astype(np.int64)


def linear(x, weight, bias):
    """``x @ weight.T + bias``, written as a product and a sum over the last axis.

    A matrix-product kernel sums in an order that depends on the shapes, so the
    batched trainer (weights with a leading seed axis) would round differently
    from this single network; the elementwise form gives the same bits for
    every batch shape (see :func:`cartpole_course.rl.batched.stacked_linear`).
    """
    return (x.unsqueeze(-2) * weight).sum(-1) + bias


ACTIVATIONS = {"relu": torch.relu, "sigmoid": torch.sigmoid}


def mlp(h, layers, linear_fn, activations=("relu", "sigmoid")):
    """Apply ``[(weight, bias), ...]``, with ``activations[i]`` after hidden layer ``i`` (none after the last)."""
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        h = linear_fn(h, w, b)
        if i < last:
            h = ACTIVATIONS[activations[i]](h)
    return h


def init_layer(fan_out: int, fan_in: int, generator) -> tuple:
    """Weights and biases drawn as ``torch.nn.Linear`` draws them: U(-1/sqrt(fan_in), 1/sqrt(fan_in))."""
    bound = 1.0 / math.sqrt(fan_in)
    w = torch.empty(fan_out, fan_in).uniform_(-bound, bound, generator=generator)
    b = torch.empty(fan_out).uniform_(-bound, bound, generator=generator)
    return w, b


@register_network
class PolicyNetwork(nn.Module):
    """Categorical policy: observation -> ReLU(hidden) [-> sigmoid(hidden)] -> action logits.

    Parameters
    ----------
    obs_dim : int
        Observation size (4, or 6 with the slide task's one-hot).
    n_actions : int
        Number of discrete actions.
    hidden : int
        Units per hidden layer.
    extra_sigmoid_layer : bool
        Insert a ``hidden`` x ``hidden`` layer with sigmoid activation after the
        first hidden layer (report ``002``'s network for the slide task).
    activation : {"relu", "sigmoid"}
        Activation of the first hidden layer. Report ``002``'s slide network
        replaces ReLU by sigmoid, so both its hidden layers are sigmoid.
    generator : torch.Generator, optional
        Draws the initial weights (layer by layer, weights then biases).
    """

    def __init__(self, obs_dim, n_actions=2, hidden=12, extra_sigmoid_layer=False, activation="relu", generator=None):
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
        self.obs_dim = positive_int(obs_dim, "PolicyNetwork: obs_dim")
        self.n_actions = positive_int(n_actions, "PolicyNetwork: n_actions")
        self.hidden, self.extra_sigmoid_layer = positive_int(hidden, "PolicyNetwork: hidden"), bool(extra_sigmoid_layer)
        self.activation = activation
        self.activations = (activation, "sigmoid")
        sizes = [self.obs_dim, self.hidden] + [self.hidden] * self.extra_sigmoid_layer + [self.n_actions]
        layers = [init_layer(o, i, generator) for i, o in zip(sizes[:-1], sizes[1:])]
        self.weights = nn.ParameterList([nn.Parameter(w) for w, _ in layers])
        self.biases = nn.ParameterList([nn.Parameter(b) for _, b in layers])

    def forward(self, obs):
        """Action logits, shape (..., n_actions), for observations of shape (..., obs_dim)."""
        check_obs_size(obs.shape[-1], self.obs_dim)
        return mlp(obs, list(zip(self.weights, self.biases)), linear, self.activations)

    def probabilities(self, obs):
        """Action probabilities, shape (..., n_actions)."""
        return torch.softmax(self(obs), dim=-1)

    def spec(self) -> dict:
        return {"obs_dim": self.obs_dim, "n_actions": self.n_actions, "hidden": self.hidden,
                "extra_sigmoid_layer": self.extra_sigmoid_layer, "activation": self.activation}


def check_obs_size(got: int, expected: int) -> None:
    if got != expected:
        hint = ""
        if {got, expected} == {4, 6}:
            hint = " (the slide task adds a 2-value one-hot to the 4 state values)"
        raise ValueError(f"the policy expects observations of size {expected}, got size {got}{hint}")


def stacked_linear(x, weight, bias):
    """S linear layers at once: ``x[k] @ weight[k].T + bias[k]``, elementwise (see :func:`linear`).

    Parameters
    ----------
    x : Tensor, shape (S, B, in)
    weight : Tensor, shape (S, out, in)
    bias : Tensor, shape (S, out)

    Returns
    -------
    Tensor, shape (S, B, out)
    """
    return (x.unsqueeze(-2) * weight.unsqueeze(-3)).sum(-1) + bias.unsqueeze(-2)


class StackedPolicy(nn.Module):
    """S :class:`~cartpole_course.rl.PolicyNetwork` s of one architecture, weights stacked.

    Parameters
    ----------
    policies : sequence of PolicyNetwork
        Copied, all with the same :meth:`~cartpole_course.rl.PolicyNetwork.spec`.
    """

    def __init__(self, policies):
        super().__init__()
        policies = list(policies)
        if not policies:
            raise ValueError("StackedPolicy needs at least one policy, got 0")
        for i, p in enumerate(policies):
            if not (callable(getattr(p, "spec", None)) and hasattr(p, "weights") and hasattr(p, "biases")):
                raise TypeError(f"StackedPolicy: policies[{i}] must be a PolicyNetwork, got {type(p).__name__}")
        spec = policies[0].spec()
        if any(p.spec() != spec for p in policies):
            raise ValueError("all stacked policies must have the same architecture (spec)")
        self._spec = spec
        self.obs_dim, self.n_actions = spec["obs_dim"], spec["n_actions"]
        self.activations = policies[0].activations
        n_layers = len(policies[0].weights)
        self.weights = nn.ParameterList(
            [nn.Parameter(torch.stack([p.weights[i].detach() for p in policies])) for i in range(n_layers)]
        )
        self.biases = nn.ParameterList(
            [nn.Parameter(torch.stack([p.biases[i].detach() for p in policies])) for i in range(n_layers)]
        )

    @property
    def n_seeds(self) -> int:
        return self.weights[0].shape[0]

    def forward(self, obs):
        """Logits, shape (S, B, n_actions), for observations of shape (S, B, obs_dim)."""
        check_obs_size(obs.shape[-1], self.obs_dim)
        return mlp(obs, list(zip(self.weights, self.biases)), stacked_linear, self.activations)

    def probabilities(self, obs):
        """Action probabilities, shape (S, B, n_actions)."""
        return torch.softmax(self(obs), dim=-1)

    def set_policy(self, k: int, policy: PolicyNetwork) -> None:
        """Copy ``policy``'s weights into row k."""
        with torch.no_grad():
            for dst, src in zip(self.weights, policy.weights):
                dst[k] = src
            for dst, src in zip(self.biases, policy.biases):
                dst[k] = src

    def unstack(self, k: int) -> PolicyNetwork:
        """Row k as a :class:`~cartpole_course.rl.PolicyNetwork` (a copy)."""
        policy = PolicyNetwork(**self._spec)
        with torch.no_grad():
            for dst, src in zip(policy.weights, self.weights):
                dst.copy_(src[k])
            for dst, src in zip(policy.biases, self.biases):
                dst.copy_(src[k])
        return policy
