"""Input checks shared by the package: each error names the argument."""

from __future__ import annotations

import numbers

import numpy as np

from .params import CartPoleParams


def as_state(state, name: str = "state", allow_nonfinite: bool = False) -> np.ndarray:
    """``state`` as a float64 array of shape (..., 4), finite, or a clear error."""
    try:
        arr = np.asarray(state, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(state).__name__}") from exc
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(
            f"{name} must have shape (..., 4) = [x, x_dot, theta, theta_dot], "
            f"got shape {arr.shape}"
        )
    if not allow_nonfinite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf in an array of shape {arr.shape}")
    return arr


def as_force(force, state_shape: tuple, name: str = "force") -> np.ndarray:
    """``force`` as a float64 array that broadcasts to the batch shape ``state_shape[:-1]``."""
    try:
        arr = np.asarray(force, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a number or an array of numbers, got {type(force).__name__}") from exc
    batch = tuple(state_shape[:-1])
    if arr.ndim == len(batch) + 1 and arr.shape[-1] == 1:
        arr = arr[..., 0]  # accept (..., 1), the shape of a 1-input policy a = K s
    try:
        ok = np.broadcast_shapes(arr.shape, batch) == batch
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(
            f"{name} must be a scalar or have the batch shape {batch} of the state, "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf")
    return arr


def check_params(params, name: str = "params") -> CartPoleParams:
    if not isinstance(params, CartPoleParams):
        raise TypeError(f"{name} must be a CartPoleParams, got {type(params).__name__}")
    return params


def as_matrix(value, shape: tuple, name: str) -> np.ndarray:
    """A finite float64 array of exactly ``shape``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}") from exc
    if arr.shape != tuple(shape):
        raise ValueError(f"Incompatible dimensions of {name}: expected {tuple(shape)} but found {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf")
    return arr


# --- matrices of linear systems and quadratic weights (lqr, mpc) -----------------
def square_matrix(value, name):
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}") from exc
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be a square 2-D array (n, n), got shape {arr.shape}")
    return as_matrix(arr, arr.shape, name)


def weight_matrix(value, n, name):
    """A symmetric (n, n) weight; a scalar is accepted when n == 1."""
    arr = np.asarray(value, dtype=np.float64) if isinstance(value, numbers.Real) else value
    if n == 1 and np.ndim(arr) == 0:
        arr = np.reshape(arr, (1, 1))
    arr = as_matrix(arr, (n, n), name)
    asym = float(np.max(np.abs(arr - arr.T)))
    if asym > 1e-10 * max(1.0, float(np.max(np.abs(arr)))):
        raise ValueError(f"{name} must be symmetric; max |{name} - {name}.T| = {asym:.3g}")
    return arr


def check_definite(arr, name, sign, strict, form):
    """Check the sign of the eigenvalues (sign=-1: negative, +1: positive)."""
    eig = np.linalg.eigvalsh(arr) * sign  # >= 0 when arr has the wanted sign
    tol = 1e-10 * max(1.0, float(np.max(np.abs(arr))))
    worst = float(np.min(eig))
    ok = worst > tol if strict else worst >= -tol
    if not ok:
        kind = ("negative " if sign < 0 else "positive ") + ("definite" if strict else "semidefinite")
        hint = (" (reward form: pass R_s = -Q, R_a = -R)" if form == "reward"
                else " (cost form: pass Q = -R_s, R = -R_a)")
        raise ValueError(
            f"{name} must be {kind}{hint}; its eigenvalues are {np.round(np.linalg.eigvalsh(arr), 6).tolist()}"
        )


def check_system(Ts, Ta, names=("Ts", "Ta")):
    Ts = square_matrix(Ts, names[0])
    n = Ts.shape[0]
    Ta = as_matrix(Ta, np.shape(Ta), names[1])
    if Ta.ndim != 2 or Ta.shape[0] != n:
        raise ValueError(
            f"Incompatible dimensions of {names[1]}: expected ({n}, m) to match {names[0]} "
            f"of shape {Ts.shape}, but found {Ta.shape}"
        )
    return Ts, Ta


def check_rewards(Rs, Ra, n, m):
    Rs = weight_matrix(Rs, n, "Rs")
    Ra = weight_matrix(Ra, m, "Ra")
    check_definite(Rs, "Rs", -1, strict=False, form="reward")
    check_definite(Ra, "Ra", -1, strict=True, form="reward")
    return Rs, Ra


def positive_dt(dt, name="dt"):
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
        raise TypeError(f"{name} must be a real number (s), got {type(dt).__name__}")
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"{name} must be finite and > 0 (s), got {dt!r}")
    return float(dt)


# --- tolerances (basins, metrics) ---------------------------------------------------
def tolerances(tol, name: str = "tol") -> np.ndarray:
    """A band half-width per state component: a number or 4 numbers, finite and > 0, as shape (4,)."""
    try:
        t = np.asarray(tol, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a number or 4 numbers, got {type(tol).__name__}") from exc
    if t.shape not in ((), (4,)):
        raise ValueError(f"{name} must be a number or have shape (4,), got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(t <= 0):
        raise ValueError(f"{name} must be finite and > 0, got {np.atleast_1d(t).tolist()}")
    return np.broadcast_to(t, (4,)).copy()


# --- files (loaders) ------------------------------------------------------------------
def file_kind(path) -> str:
    """What the file at ``path`` looks like, in words: "a numpy .npz archive", "text", "a truncated zip", ...

    Reads only the first bytes and, for a zip archive, its table of contents: enough to
    tell a torch file (``torch.save``: a zip with a ``data.pkl`` entry), a numpy ``.npz``
    (a zip of ``.npy`` files), a damaged or truncated zip, a ``.npy`` array, a pickle
    and text apart, for a loader's error message.
    """
    import zipfile
    from pathlib import Path

    path = Path(path)
    if path.is_dir():
        return "a directory"
    with open(path, "rb") as fh:
        head = fh.read(4096)
    if not head:
        return "an empty file"
    if head[:2] == b"PK":
        try:
            with zipfile.ZipFile(path) as z:
                names = z.namelist()
        except (zipfile.BadZipFile, OSError, EOFError, ValueError):
            return f"a truncated or damaged zip archive ({path.stat().st_size} bytes)"
        if any(n.rsplit("/", 1)[-1] == "data.pkl" for n in names):
            return "a torch file (torch.save)"
        if names and all(n.endswith(".npy") for n in names):
            shown = ", ".join(n[:-4] for n in names[:6]) + (", ..." if len(names) > 6 else "")
            return f"a numpy .npz archive (arrays: {shown})"
        return f"a zip archive of {len(names)} files, neither numpy's .npz nor torch's"
    if head.startswith(b"\x93NUMPY"):
        return "a numpy .npy array (np.save), not an .npz archive"
    if head[:1] == b"\x80":
        return "a pickle (or a legacy torch.save file)"
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        if b"\x00" not in head[:1024]:
            return "text"
        return "binary data of an unknown kind"
    first = text.strip().splitlines()[0][:40] if text.strip() else ""
    return f"text (starting {first!r})" if first else "text (blank)"


def check_file_kind(path, expected: str, accept: tuple, what: str = "path", error=ValueError) -> str:
    """Refuse a file whose :func:`file_kind` does not start with one of ``accept``, naming it.

    ``expected`` is the phrase of the message ("a torch state-dict file written by
    save_policies"); ``accept`` the prefixes of the kinds that may go on to the real
    reader, which still may fail on a damaged entry. Returns the kind. A missing file
    is a ``FileNotFoundError``.
    """
    from pathlib import Path

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{what}: no file at {path} (expected {expected})")
    kind = file_kind(path)
    if not kind.startswith(tuple(accept)):
        raise error(f"{what} {path}: expected {expected}, but found {kind}")
    return kind


def positive_int(value, name: str, least: int = 1) -> int:
    """An integer >= ``least`` (a size, a count), as int: a TypeError for a non-integer, a ValueError below."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= {least}, got {value!r} ({type(value).__name__})")
    if value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)
