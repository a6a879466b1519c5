"""Mutable state: `Data` for one instant, `Trajectory` for a history. The Model never changes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Data:
    """The state of a model at one instant, and scratch the solvers reuse."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    lam: np.ndarray
    f: np.ndarray  # driver targets f(t), f'(t), f''(t)
    fd: np.ndarray
    fdd: np.ndarray

    @classmethod
    def zeros(cls, model) -> Data:
        n, m, nd = model.n_coords, model.n_rows, model.functions.count
        return cls(
            0.0, model.q_ref.copy(), np.zeros(n), np.zeros(n), np.zeros(m), np.zeros(nd), np.zeros(nd), np.zeros(nd)
        )


@dataclass
class Trajectory:
    """Samples of a run. `status` is "ok", or why the run stopped early ("lockup", "branch_jump",
    "newton_failed", "diverged", "interrupted"); the arrays then hold the samples before the stop."""

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    f: np.ndarray
    fd: np.ndarray
    fdd: np.ndarray
    lam: np.ndarray | None = None
    status: str = "ok"
    message: str = ""
    details: list[str] = field(default_factory=list)
    stats: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.time)

    def truncated(self, n: int) -> Trajectory:
        cut = {
            k: (getattr(self, k)[:n] if getattr(self, k) is not None else None)
            for k in ("time", "q", "qd", "qdd", "f", "fd", "fdd", "lam")
        }
        return Trajectory(**cut, status=self.status, message=self.message, details=self.details, stats=self.stats)
