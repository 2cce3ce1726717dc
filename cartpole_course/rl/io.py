"""Saving and loading trained networks: a numpy ``.npz`` of the weights and a JSON header, read without pickle.

The file (format 2) is a numpy ``.npz`` archive, the kind ``np.savez_compressed``
writes, read back with ``np.load(path, allow_pickle=False)``: numpy alone can
read it, and nothing in it is pickled. It holds

* ``header``: a 0-d string array (``np.array(json_text)``) holding the JSON::

      {"format": 2,
       "groups": {"<group>": [{"class": "PolicyNetwork", "spec": {...}, "params": ["weights.0", ...]}, ...]}}

  for a file of :func:`save_policies` (named lists of networks), or
  ``{"format": 2, "policy": {"class": ..., "spec": ..., "params": [...]}}`` for
  one network of :func:`save_policy`. ``class`` names a network class known to
  :func:`load_policy` (the course's networks register themselves with
  :func:`register_network`), ``spec`` is what its constructor needs (its
  ``spec()`` method), and ``params`` the names of its state dict, in order;
* one array per tensor of each network's state dict, with the tensor's dtype
  (float32) and shape, under the key ``"<group>/<index>/<param>"`` (for
  example ``"c0_policy/3/weights.0"``), or ``"policy/<param>"`` for one network.

So, with numpy only::

    with np.load("results/pg_cartpole/networks.npz", allow_pickle=False) as z:
        header = json.loads(z["header"].item())
        w = z["c0_policy/3/weights.0"]          # float32, (128, 4)

The arrays are written in a fixed order with fixed zip timestamps, so the same
weights give the same bytes. :func:`load_policy` and :func:`load_policies`
rebuild the networks bit-exactly: a stored array must have the shape and dtype
of the network's tensor, and the weights are copied unchanged.

Format 1, the torch files (``.pt``) that earlier versions wrote with
``torch.save`` (a dict ``{"format", "class", "spec", "state_dict"}``, or
``{"format", "groups"}``), is still read, with ``torch.load(weights_only=True)``;
:func:`convert_torch_file` rewrites one as format 2 and checks that every
tensor survives bit-exactly. New files are always format 2, and their name
must end in ``.npz``.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from .nets import register_network, registered_networks

__all__ = ["FORMAT", "TORCH_FORMAT", "convert_torch_file", "load_policies", "load_policy", "register_network",
           "save_policies", "save_policy"]

#: The format :func:`save_policy` and :func:`save_policies` write (a numpy .npz with a JSON header).
FORMAT = 2
#: The older format, a ``torch.save`` file, which the loaders still read.
TORCH_FORMAT = 1
#: The key of the JSON header in a format-2 file.
HEADER = "header"

#: What :func:`load_policy` and :func:`load_policies` read, for their error messages.
EXPECTED = ("a network file written by save_policy or save_policies (cartpole_course.rl.io): a numpy .npz "
            "of the weights with a JSON 'header' (format 2), or an older torch file (format 1)")

#: Zip entries get this timestamp, so that the same weights give the same bytes.
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def _known():
    from . import actor_critic, reinforce  # noqa: F401  (register PolicyNetwork, MLPPolicy, ValueNetwork)

    return registered_networks()


# ------------------------------------------------------------------ writing
def _as_array(name, tensor, where) -> np.ndarray:
    try:
        return tensor.detach().cpu().contiguous().numpy().copy()
    except (TypeError, RuntimeError) as exc:   # a dtype numpy has not (bfloat16)
        raise TypeError(f"{where}: cannot store the tensor {name!r} ({tensor.dtype}) as a numpy array: {exc}") from None


def _entry(policy, where) -> tuple:
    """The header entry of ``policy`` and its arrays ``{param: ndarray}``."""
    if type(policy).__name__ not in _known():
        raise TypeError(f"cannot save a {type(policy).__name__}: not a registered network "
                        f"(known: {sorted(_known())})")
    state = policy.state_dict()
    return _entry_of(type(policy).__name__, policy.spec(), state, where)


def _entry_of(cls: str, spec, state, where) -> tuple:
    spec = dict(spec)
    try:
        json.dumps(spec, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{where}: the spec {spec} of a {cls} is not plain JSON data: {exc}") from None
    arrays = {str(name): _as_array(name, t, where) for name, t in state.items()}
    return {"class": cls, "spec": spec, "params": list(arrays)}, arrays


def _check_suffix(path) -> Path:
    path = Path(path)
    if path.suffix != ".npz":
        old = (" (.pt torch files are format 1, which the loaders still read but nothing writes any more)"
               if path.suffix in (".pt", ".pth") else "")
        raise ValueError(f"cannot save networks to {path}: a network file is a numpy .npz archive (format 2), so "
                         f"its name must end in .npz, for example {path.with_suffix('.npz').name}{old}")
    return path


def _write(path, header: dict, arrays: dict) -> Path:
    """Write a format-2 file: ``header`` as JSON, then the arrays in order (atomically, via a temporary file)."""
    path = _check_suffix(path)
    text = json.dumps(header, allow_nan=False, ensure_ascii=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            for key, arr in [(HEADER, np.array(text)), *arrays.items()]:
                info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                with z.open(info, "w", force_zip64=True) as fh:   # as np.savez_compressed does
                    np.lib.format.write_array(fh, np.asanyarray(arr), allow_pickle=False)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def save_policy(policy, path) -> None:
    """Write one network (architecture and weights) to ``path``, a name ending in ``.npz`` (format 2)."""
    _check_suffix(path)
    entry, arrays = _entry(policy, str(path))
    _write(path, {"format": FORMAT, "policy": entry}, {f"policy/{k}": v for k, v in arrays.items()})


def _group_arrays(named: dict, path) -> tuple:
    groups, arrays = {}, {}
    for group, entries in named.items():
        if not isinstance(group, str) or not group or "/" in group:
            raise ValueError(f"cannot save to {path}: a group's name must be a non-empty str without '/', "
                             f"got {group!r}")
        groups[group] = []
        for i, (entry, params) in enumerate(entries):
            groups[group].append(entry)
            arrays.update({f"{group}/{i}/{k}": v for k, v in params.items()})
    return {"format": FORMAT, "groups": groups}, arrays


def save_policies(policies, path, **groups) -> None:
    """Write several networks to one file: ``policies`` (a list), or named lists as keywords.

    ``policies`` is stored as the group ``"policies"``; ``path`` must end in ``.npz``.
    """
    _check_suffix(path)
    named = dict(groups)
    if policies is not None:
        named["policies"] = list(policies)
    named = {k: [_entry(p, f"{path}[{k}][{i}]") for i, p in enumerate(v)] for k, v in named.items()}
    _write(path, *_group_arrays(named, path))


# ------------------------------------------------------------------ reading
def _read_torch(path):
    """The dict of a format-1 torch file, or a clear error."""
    import pickle
    import zlib

    import torch

    try:
        data = torch.load(path, weights_only=True)
    except pickle.UnpicklingError as exc:   # weights_only refuses a pickled object that is not plain data
        first = str(exc).strip().splitlines()[-1][:200]
        raise ValueError(f"policy file {path}: expected {EXPECTED}, but found a torch file holding pickled "
                         f"objects other than tensors and plain values ({first})") from None
    except (RuntimeError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as exc:
        raise ValueError(f"policy file {path}: expected {EXPECTED}, but found a damaged torch file "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})") from None
    if not isinstance(data, dict) or data.get("format") != TORCH_FORMAT:
        found = (f"format {data.get('format')!r}" if isinstance(data, dict) and "format" in data
                 else f"a torch file holding a {type(data).__name__}"
                 + (f" with keys {sorted(map(str, data))[:8]}" if isinstance(data, dict) else ""))
        raise ValueError(f"{path} is not a policy file of format {TORCH_FORMAT} (a torch file written by "
                         f"cartpole_course.rl.io): expected {EXPECTED}, but found {found}")
    return data


def _damaged_npz(path, exc):
    if isinstance(exc, ValueError) and "allow_pickle" in str(exc):
        return ValueError(f"policy file {path}: expected {EXPECTED}, but found a numpy .npz archive holding "
                          f"pickled objects (object arrays), which are never loaded")
    return ValueError(f"policy file {path}: expected {EXPECTED}, but found a damaged numpy .npz archive "
                      f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})")


_NPZ_ERRORS = (zipfile.BadZipFile, OSError, EOFError, ValueError)


def _npz_header(z, path, kind) -> dict:
    if HEADER not in z.files:
        raise ValueError(f"policy file {path}: expected {EXPECTED}, but found {kind}, with no {HEADER!r} entry")
    import zlib

    try:
        raw = z[HEADER]
    except (*_NPZ_ERRORS, zlib.error) as exc:
        raise _damaged_npz(path, exc) from None
    if raw.shape != () or raw.dtype.kind != "U":
        raise ValueError(f"policy file {path}: its {HEADER!r} must be a 0-d string array holding JSON, but found "
                         f"a {raw.dtype} array of shape {raw.shape}")
    try:
        header = json.loads(raw.item())
    except json.JSONDecodeError as exc:
        raise ValueError(f"policy file {path}: its {HEADER!r} is not JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        found = (f"is of format {header.get('format')!r}, not {FORMAT}"
                 if isinstance(header, dict) and "format" in header else f"holds a {type(header).__name__}"
                 + (f" with keys {sorted(map(str, header))[:8]}" if isinstance(header, dict) else ""))
        raise ValueError(f"policy file {path}: expected {EXPECTED}, but found {kind} whose header {found}")
    return header


def _keys(header) -> list:
    """Every array key the header names, in order (for a header whose entries have well-formed params)."""
    if "groups" in header:
        out = []
        for g, entries in header["groups"].items():
            for i, e in enumerate(entries):
                out += [f"{g}/{i}/{p}" for p in e["params"]]
        return out
    return [f"policy/{p}" for p in header["policy"]["params"]]


def _check_npz_entry(entry, where):
    if not isinstance(entry, dict) or not {"class", "spec", "params"} <= set(entry):
        found = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
        raise ValueError(f"{where}: expected a saved network, a dict with 'class', 'spec' and 'params', "
                         f"but found {found}")
    if not isinstance(entry["spec"], dict):
        raise ValueError(f"{where}: expected its 'spec' to be a dict of constructor arguments, but found a "
                         f"{type(entry['spec']).__name__}")
    params = entry["params"]
    if not isinstance(params, list) or not all(isinstance(p, str) for p in params) or len(set(params)) != len(params):
        raise ValueError(f"{where}: expected its 'params' to be a list of distinct names, but found {params!r}"[:300])


class _Opened:
    """A policy file of either format: ``data`` (the header, or the torch dict) and the arrays on demand."""

    def __init__(self, path):
        from .._validate import check_file_kind

        self.path = path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"no saved policy at {path}")
        kind = check_file_kind(path, EXPECTED, ("a numpy .npz archive", "a torch file"), what="policy file")
        self.npz = None
        if kind.startswith("a torch file"):
            self.format, self.data = TORCH_FORMAT, _read_torch(path)
            return
        self.format = FORMAT
        try:
            self.npz = np.load(path, allow_pickle=False)
        except _NPZ_ERRORS as exc:
            raise _damaged_npz(path, exc) from None
        try:
            self.data = _npz_header(self.npz, path, kind)
        except BaseException:
            self.close()
            raise

    def close(self):
        if self.npz is not None:
            self.npz.close()
            self.npz = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def check_arrays(self):
        """Refuse arrays that the header does not list (format 2)."""
        if self.npz is None:
            return
        listed = set(_keys(self.data))
        extra = sorted(set(self.npz.files) - listed - {HEADER})
        if extra:
            raise ValueError(f"{self.path}: holds arrays that its header does not list: {extra[:8]}"
                             + (f" and {len(extra) - 8} more" if len(extra) > 8 else ""))

    def state_dict(self, entry, prefix, where) -> dict:
        """The tensors of a format-2 entry whose arrays are under ``prefix``."""
        import zlib

        import torch

        out = {}
        for p in entry["params"]:
            key = f"{prefix}/{p}"
            if key not in self.npz.files:
                raise ValueError(f"{where}: its header lists the weight {p!r}, but the archive has no array {key!r}")
            try:
                arr = self.npz[key]
            except (*_NPZ_ERRORS, zlib.error) as exc:
                raise _damaged_npz(self.path, exc) from None
            try:
                out[p] = torch.from_numpy(np.ascontiguousarray(arr))
            except TypeError as exc:   # a dtype torch has not (strings, unsigned of some sizes)
                raise ValueError(f"{where}: the weight {p!r} is a {arr.dtype} array, which is no tensor: "
                                 f"{exc}") from None
        return out

    def entry(self, raw, prefix, where) -> dict:
        """A raw entry as ``{"class", "spec", "state_dict"}`` (format 2: after checking it)."""
        if self.npz is None:
            return raw
        _check_npz_entry(raw, where)
        return {"class": raw["class"], "spec": raw["spec"], "state_dict": self.state_dict(raw, prefix, where),
                "exact_dtypes": True}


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
    if entry.get("exact_dtypes"):   # format 2: the stored dtype is the network's (no silent cast)
        own = policy.state_dict()
        for name, t in entry["state_dict"].items():
            if name in own and t.dtype != own[name].dtype:
                raise ValueError(f"{where}: the saved weight {name!r} is {t.dtype}, but a {cls.__name__}'s is "
                                 f"{own[name].dtype}")
    try:
        policy.load_state_dict(entry["state_dict"])
    except RuntimeError as exc:   # torch: missing or unexpected keys, size mismatch
        detail = " ".join(str(exc).split())
        raise ValueError(f"{where}: the saved weights do not fit a {cls.__name__} of spec {spec}: {detail}") from exc
    return policy


def load_policy(path, *, obs_dim: int | None = None, n_actions: int | None = None):
    """A network written by :func:`save_policy` (format 2, ``.npz``; or an older format-1 torch file).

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
        another ``.npz`` or text, a truncated or damaged one, a header missing or
        not JSON, or weights that do not fit the saved network); the message names
        the file, what was expected and what was found.
    """
    with _Opened(path) as f:
        if "groups" in f.data:
            raise ValueError(f"{path} holds several policies; use load_policies")
        if f.npz is not None and "policy" not in f.data:
            raise ValueError(f"{path}: expected its header to hold 'policy' (one network) or 'groups', but found "
                             f"the keys {sorted(f.data)}")
        raw = f.data["policy"] if f.npz is not None else f.data
        entry = f.entry(raw, "policy", str(path))
        f.check_arrays()
        return _build(entry, str(path), obs_dim, n_actions)


def load_policies(path, group: str = "policies", *, obs_dim: int | None = None, n_actions: int | None = None):
    """The list of networks ``group`` written by :func:`save_policies` (format 2, or an older torch file).

    Raises as :func:`load_policy` does, and ``KeyError`` for a group the file does not hold.
    """
    with _Opened(path) as f:
        groups = f.data.get("groups")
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
        entries = [f.entry(e, f"{group}/{i}", f"{path}[{group}][{i}]") for i, e in enumerate(groups[group])]
        if f.npz is not None:
            for g, es in groups.items():   # every entry well formed, so that _keys can list them
                if not isinstance(es, list):
                    raise ValueError(f"{path}[{g}]: expected a list of saved policies, but found a {type(es).__name__}")
                for i, e in enumerate(es):
                    _check_npz_entry(e, f"{path}[{g}][{i}]")
            f.check_arrays()
        return [_build(e, f"{path}[{group}][{i}]", obs_dim, n_actions) for i, e in enumerate(entries)]


# ------------------------------------------------------------------ converting
def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def convert_torch_file(src, dst, *, overwrite: bool = False) -> dict:
    """Rewrite the format-1 torch file ``src`` as the format-2 ``.npz`` ``dst``, and check it bit by bit.

    Every tensor of ``src`` is stored with its dtype and shape; then ``dst`` is
    read back twice, with numpy alone (``np.load(allow_pickle=False)``) and
    through :func:`load_policies` / :func:`load_policy` (the networks rebuilt), and
    each tensor must equal the original bit for bit (NaN weights of a diverged
    run included). On any difference ``dst`` is removed and a ``RuntimeError``
    raised. ``src`` is left as it is.

    Returns ``{"src", "dst", "networks", "tensors", "bytes_before", "bytes_after"}``.
    """
    src, dst = Path(src), _check_suffix(dst)
    if not src.exists():
        raise FileNotFoundError(f"no saved policy at {src}")
    if dst.resolve() == src.resolve():
        raise ValueError(f"convert_torch_file: the destination {dst} is the source")
    if dst.exists() and not overwrite:
        raise FileExistsError(f"convert_torch_file: {dst} exists already (pass overwrite=True to replace it)")
    with _Opened(src) as f:
        if f.format != TORCH_FORMAT:
            raise ValueError(f"convert_torch_file: {src} is of format {f.format} already (not a torch file)")
        data = f.data

    def raw(entry, where):
        if not isinstance(entry, dict) or not {"class", "spec", "state_dict"} <= set(entry):
            _build(entry, where)   # raises the loader's message
        if not isinstance(entry["state_dict"], dict) or not isinstance(entry["spec"], dict):
            raise ValueError(f"{where}: expected a dict 'spec' and a dict 'state_dict' of tensors, but found a "
                             f"{type(entry['spec']).__name__} and a {type(entry['state_dict']).__name__}")
        return entry["class"], entry["spec"], entry["state_dict"]

    if "groups" in data:
        groups = data["groups"]
        if not isinstance(groups, dict) or not all(isinstance(v, (list, tuple)) for v in groups.values()):
            raise ValueError(f"{src}: expected its 'groups' to be a dict of named lists of policies")
        originals = {g: [raw(e, f"{src}[{g}][{i}]") for i, e in enumerate(v)] for g, v in groups.items()}
        named = {g: [_entry_of(c, s, sd, f"{src}[{g}][{i}]") for i, (c, s, sd) in enumerate(v)]
                 for g, v in originals.items()}
        header, arrays = _group_arrays(named, dst)
        tensors = {f"{g}/{i}/{k}": t for g, v in originals.items() for i, (_, _, sd) in enumerate(v)
                   for k, t in sd.items()}
    else:
        c, s, sd = raw(data, str(src))
        entry, params = _entry_of(c, s, sd, str(src))
        header, arrays = {"format": FORMAT, "policy": entry}, {f"policy/{k}": v for k, v in params.items()}
        tensors = {f"policy/{k}": t for k, t in sd.items()}
    _write(dst, header, arrays)
    try:
        problems = []
        with np.load(dst, allow_pickle=False) as z:   # numpy alone
            if json.loads(z[HEADER].item()) != header:
                problems.append("the header read back differs")
            if set(z.files) != set(tensors) | {HEADER}:
                problems.append(f"the arrays read back differ: {sorted(set(z.files) ^ (set(tensors) | {HEADER}))[:5]}")
            for key, t in tensors.items():
                if key in z.files and not _same_bits(z[key], t.detach().cpu().contiguous().numpy()):
                    problems.append(f"{key} differs")
        if "groups" in header:   # and the networks rebuilt by the loader
            for g in header["groups"]:
                for i, net in enumerate(load_policies(dst, g)):
                    for k, t in net.state_dict().items():
                        if not _same_bits(t.numpy(), tensors[f"{g}/{i}/{k}"].detach().cpu().contiguous().numpy()):
                            problems.append(f"{g}/{i}/{k} differs once loaded")
        else:
            for k, t in load_policy(dst).state_dict().items():
                if not _same_bits(t.numpy(), tensors[f"policy/{k}"].detach().cpu().contiguous().numpy()):
                    problems.append(f"policy/{k} differs once loaded")
        if problems:
            raise RuntimeError(f"convert_torch_file: {dst} does not hold {src} bit-exactly: {'; '.join(problems[:5])}")
    except BaseException:
        dst.unlink(missing_ok=True)
        raise
    networks = sum(len(v) for v in header["groups"].values()) if "groups" in header else 1
    return {"src": str(src), "dst": str(dst), "networks": networks, "tensors": len(tensors),
            "bytes_before": src.stat().st_size, "bytes_after": dst.stat().st_size}
