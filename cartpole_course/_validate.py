"""Input checks shared by the package: each error names the argument."""

from __future__ import annotations

import math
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


# --- numbers: integers (sizes, counts, seeds) and positive reals (limits, rates, gains) ---
# The one check of each, with the house's two ways of wording a refusal:
# * one error (``error``, ValueError by default) for both a wrong type and a wrong value,
#   whose message states the whole requirement: "n must be an integer >= 1, got 2.5";
# * a ``type_error`` (TypeError) distinct from ``error``: each message then says its
#   half, the TypeError the type ("steps must be an integer, got 2.5 (float)"), the
#   ValueError the bound ("steps must be >= 1, got 0").
# ``what`` replaces the generated phrase in both messages ("a non-zero integer (-1: all
# cores)"); ``note`` is appended to each phrase in parentheses (a unit "N", "s", or a
# hint "inf: no limit"). A non-number's message adds its type: "got '3' (str)".
def _refuse(error, name, phrase, value, typed=False):
    got = f"{value!r} ({type(value).__name__})" if typed else repr(value)
    raise error(f"{name} must be {phrase}, got {got}")


def _noted(phrase: str, note) -> str:
    return f"{phrase} ({note})" if note else phrase


def _alternatives(allow) -> tuple[str, str]:
    """The ("None or ", " or -1") around a phrase, for the values ``allow`` lets through (inf: see positive_real)."""
    others = [str(a) for a in allow if a is not None and a != math.inf]
    return ("None or " if any(a is None for a in allow) else ""), "".join(f" or {a}" for a in others)


def integer(value, name: str, least=None, most=None, *, allow=(), exclude=(), error=ValueError,
            type_error=None, what=None, note=None):
    """``value`` as an int: an integer (a numpy integer too; a bool or a float is refused) in ``[least, most]``.

    ``least``/``most`` may be None (unbounded). ``allow`` holds values accepted besides
    (``None``, or ``-1`` beside ``least=1``), returned as they are; ``exclude`` integers
    refused inside the bounds (``0`` for a non-zero count of jobs). The errors and
    messages follow the two styles described above: by default a ValueError
    "{name} must be an integer >= 1, got 0" for both failures.
    """
    if value is None and any(a is None for a in allow):
        return None
    if least is not None and most is not None:
        bound = f"in [{least}, {most}]"
    elif least is not None or most is not None:
        bound = f">= {least}" if least is not None else f"<= {most}"
    else:
        bound = ""
    if exclude:
        bound = (bound + " and " if bound else "") + "other than " + " or ".join(str(e) for e in exclude)
    before, after = _alternatives(allow)
    split = type_error is not None and type_error is not error
    full = what or _noted(f"{before}an integer{' ' + bound if bound else ''}{after}", note)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        phrase = what or (_noted(f"{before}an integer{after}", note) if split else full)
        _refuse(type_error or error, name, phrase, value, typed=True)
    v = int(value)
    if v in allow:
        return v
    if (least is not None and v < least) or (most is not None and v > most) or v in exclude:
        phrase = what or (_noted(f"{bound}{after}", note) if split else full)
        _refuse(error, name, phrase, value)
    return v


def positive_int(value, name: str, least: int = 1) -> int:
    """An integer >= ``least`` (a size, a count), as int: a TypeError for a non-integer, a ValueError below.

    Both messages state the whole requirement: "obs_dim must be an integer >= 1, got 0".
    """
    return integer(value, name, least, type_error=TypeError, what=f"an integer >= {least}")


def positive_real(value, name: str, *, zero=False, most=None, allow=(), error=ValueError, type_error=None,
                  kind="a number", what=None, note=None):
    """``value`` as a float: a real number (numpy's too; a bool is refused), finite and > 0 (``zero``: >= 0).

    With ``most`` it must be in (0, most] ([0, most] with ``zero``), and the phrase
    says so: "gamma must be in (0, 1], got 1.5".
    ``allow`` holds values accepted besides, returned as they are: ``None``, or
    ``math.inf`` for "no limit" (the phrase then reads "a number > 0", not "a finite
    number > 0"; a ``note`` such as "inf: no limit" says so). ``kind`` names the type
    in a type error ("a real number"). The errors and messages follow the two styles
    described above: by default a ValueError "{name} must be a finite number > 0,
    got -1.0" for both failures.
    """
    if value is None and any(a is None for a in allow):
        return None
    op = ">= 0" if zero else "> 0"
    before, after = _alternatives(allow)
    finite = math.inf not in allow
    split = type_error is not None and type_error is not error
    noun = kind.split(" ", 1)[1] if kind.startswith(("a ", "an ")) else kind
    if most is not None:
        interval = f"in {'[' if zero else '('}0, {most:g}]"
        full = what or _noted(f"{before}{interval}{after}", note)
    else:
        full = what or _noted(f"{before}{'a finite ' + noun if finite else kind} {op}{after}", note)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        phrase = what or (_noted(f"{before}{kind}{after}", note) if split else full)
        _refuse(type_error or error, name, phrase, value, typed=True)
    try:
        v = float(value)
    except OverflowError:  # an int beyond float's range
        v = math.inf if value > 0 else -math.inf
    if v in allow:
        return v
    if math.isnan(v) or math.isinf(v) or v < 0 or (v == 0 and not zero) or (most is not None and v > most):
        short = interval if most is not None else f"{'finite and ' if finite else ''}{op}"
        phrase = what or (_noted(f"{short}{after}", note) if split else full)
        _refuse(error, name, phrase, value)
    return v


def positive_dt(dt, name="dt"):
    """A time step (s): a TypeError for a non-number, a ValueError unless finite and > 0."""
    return positive_real(dt, name, type_error=TypeError, kind="a real number", note="s")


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
