"""Saving and loading trained networks: torch state dicts, read back with ``weights_only=True``.

A saved policy is a dict ``{"format", "class", "spec", "state_dict"}`` written
by ``torch.save``. It holds only tensors and plain values, so
``torch.load(path, weights_only=True)`` reads it without running any pickled
code. ``spec`` is what the network's constructor needs (its ``spec()``
method), and ``class`` names a network class known to :func:`load_policy`.
The course's networks register themselves with :func:`register_network`.
"""

from __future__ import annotations

from pathlib import Path

from .nets import register_network, registered_networks

__all__ = ["load_policies", "load_policy", "register_network", "save_policies", "save_policy"]

FORMAT = 1


def _known():
    from . import actor_critic, reinforce  # noqa: F401  (register PolicyNetwork, MLPPolicy, ValueNetwork)

    return registered_networks()


def _entry(policy) -> dict:
    if type(policy).__name__ not in _known():
        raise TypeError(f"cannot save a {type(policy).__name__}: not a registered network "
                        f"(known: {sorted(_known())})")
    return {"class": type(policy).__name__, "spec": policy.spec(), "state_dict": policy.state_dict()}


def _build(entry, where, obs_dim=None, n_actions=None):
    if not isinstance(entry, dict) or not {"class", "spec", "state_dict"} <= set(entry):
        found = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
        raise ValueError(f"{where}: expected a saved network, a dict with 'class', 'spec' and 'state_dict', "
                         f"but found {found}")
    cls = _known().get(entry.get("class"))
    if cls is None:
        raise ValueError(f"{where}: unknown network class {entry.get('class')!r} (known: {sorted(_known())})")
    spec = dict(entry["spec"])
    for name, want in (("obs_dim", obs_dim), ("n_actions", n_actions)):
        if want is not None and name in spec and int(spec[name]) != int(want):
            raise ValueError(f"{where}: the saved policy takes {name} = {spec[name]}, but {want} was asked for"
                             + (" (the slide task adds a 2-value one-hot to the 4 state values)"
                                if name == "obs_dim" and {int(spec[name]), int(want)} == {4, 6} else ""))
    try:
        policy = cls(**spec)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: the saved spec {spec} does not build a {cls.__name__}: {exc}") from exc
    try:
        policy.load_state_dict(entry["state_dict"])
    except RuntimeError as exc:   # torch: missing or unexpected keys, size mismatch
        detail = " ".join(str(exc).split())
        raise ValueError(f"{where}: the saved weights do not fit a {cls.__name__} of spec {spec}: {detail}") from exc
    return policy


def save_policy(policy, path) -> None:
    """Write one network (architecture and weights) to ``path``."""
    import torch

    torch.save({"format": FORMAT, **_entry(policy)}, path)


def save_policies(policies, path, **groups) -> None:
    """Write several networks to one file: ``policies`` (a list), or named lists as keywords."""
    import torch

    named = dict(groups)
    if policies is not None:
        named["policies"] = list(policies)
    torch.save({"format": FORMAT, "groups": {k: [_entry(p) for p in v] for k, v in named.items()}}, path)


#: What :func:`load_policy` and :func:`load_policies` read, for their error messages.
EXPECTED = "a torch state-dict file written by save_policy or save_policies (cartpole_course.rl.io)"


def _read(path):
    import pickle
    import zipfile
    import zlib

    import torch

    from .._validate import check_file_kind

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no saved policy at {path}")
    check_file_kind(path, EXPECTED, ("a torch file",), what="policy file")
    try:
        data = torch.load(path, weights_only=True)
    except pickle.UnpicklingError as exc:   # weights_only refuses a pickled object that is not plain data
        first = str(exc).strip().splitlines()[-1][:200]
        raise ValueError(f"policy file {path}: expected {EXPECTED}, but found a torch file holding pickled "
                         f"objects other than tensors and plain values ({first})") from None
    except (RuntimeError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as exc:
        raise ValueError(f"policy file {path}: expected {EXPECTED}, but found a damaged torch file "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = (f"format {data.get('format')!r}" if isinstance(data, dict) and "format" in data
                 else f"a torch file holding a {type(data).__name__}"
                 + (f" with keys {sorted(map(str, data))[:8]}" if isinstance(data, dict) else ""))
        raise ValueError(f"{path} is not a policy file of format {FORMAT} (written by cartpole_course.rl.io): "
                         f"expected {EXPECTED}, but found {found}")
    return data


def load_policy(path, *, obs_dim: int | None = None, n_actions: int | None = None):
    """A network written by :func:`save_policy`.

    Parameters
    ----------
    path : str or Path
    obs_dim, n_actions : int, optional
        What the caller's task gives; a saved policy of another size is refused
        with a clear error instead of failing inside the network.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ValueError
        If the file is not one of :func:`save_policy` (another kind of file, such as
        a numpy ``.npz`` or text, a truncated or damaged one, or weights that do not
        fit the saved network); the message names the file, what was expected and
        what was found.
    """
    data = _read(path)
    if "groups" in data:
        raise ValueError(f"{path} holds several policies; use load_policies")
    return _build(data, str(path), obs_dim, n_actions)


def load_policies(path, group: str = "policies", *, obs_dim: int | None = None, n_actions: int | None = None):
    """The list of networks ``group`` written by :func:`save_policies`.

    Raises as :func:`load_policy` does, and ``KeyError`` for a group the file does not hold.
    """
    data = _read(path)
    groups = data.get("groups")
    if groups is None:
        raise ValueError(f"{path} holds one policy; use load_policy")
    if not isinstance(groups, dict):
        raise ValueError(f"{path}: expected its 'groups' to be a dict of named lists of policies, "
                         f"but found a {type(groups).__name__}")
    if group not in groups:
        raise KeyError(f"{path} has no group {group!r}; it has {sorted(groups)}")
    if not isinstance(groups[group], (list, tuple)):
        raise ValueError(f"{path}[{group}]: expected a list of saved policies, but found a "
                         f"{type(groups[group]).__name__}")
    return [_build(e, f"{path}[{group}][{i}]", obs_dim, n_actions) for i, e in enumerate(groups[group])]
