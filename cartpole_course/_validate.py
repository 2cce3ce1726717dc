"""Input checks shared by the package: each error names the argument."""

from __future__ import annotations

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
