"""Readers of the stored control studies: the actuator-limits chapter's MPC basin."""

from __future__ import annotations

import numpy as np

from ..control.basins import BasinResult

__all__ = ["mpc_basin"]


def mpc_basin(stored) -> BasinResult:
    """The stored ``limits_mpc`` map as a BasinResult (``elapsed``: the study's wall time)."""
    a, cfg = stored.arrays("mpc"), stored.summary["config"]
    return BasinResult(theta_grid=a["theta"], theta_dot_grid=a["theta_dot"], success=a["success"],
                       left_track=a["left_track"], final_states=a["final_states"],
                       area_fraction=float(a["success"].mean()), steps=cfg["steps"], hold_steps=cfg["hold_steps"],
                       tol=np.asarray(cfg["tol"]), force_limit=cfg["force_limit"],
                       elapsed=float(stored.summary["wall_seconds"]))
