"""The paper's state space: poses × viewpoints and the 64-state transition graph.

Conventions (DESIGN.md, fixed):

* pose P and viewpoint V are 1-based (1…n_poses, 1…n_views);
* state s = n_poses·(V − 1) + (P − 1), 0-based;
* MATLAB label = s + 1 (the authors' numbering: label 37 = P5 V5);
* ⊞ / ⊟ are +1 / −1 modulo n on 1…n.

From (P_i, V_j) the next state is one of, in this order (the paper's)::

    (P_i, V_j), (P_i⊞1, V_j), (P_i⊞1, V_j⊟1), (P_i⊞1, V_j⊞1)

— stay (high frame rate), advance straight, advance turning to the lower
view, advance turning to the higher view.  Viewpoints change only when the
pose advances.  Column k of :attr:`StateSpace.successors` is successor k in
that order; the constants ``STAY``, ``ADVANCE``, ``TURN_MINUS`` and
``TURN_PLUS`` name the columns.

Every function accepts a Python int or an integer array and returns the
same kind; out-of-range input raises ``ValueError`` naming the argument and
the bad value.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import re

import numpy as np

from hmmgait.errors import HmmgaitError

STAY, ADVANCE, TURN_MINUS, TURN_PLUS = 0, 1, 2, 3
SUCCESSOR_KINDS = ("stay", "advance", "turn-", "turn+")


def _as_int_array(value, name: str) -> tuple[np.ndarray, bool]:
    """Return ``(array, was_scalar)``; reject non-integers with a named error."""
    arr = np.asarray(value)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.integer)
                                 or np.issubdtype(arr.dtype, np.floating)):
        raise HmmgaitError(f"{name} must be an integer or integer array, got {value!r}")
    if np.issubdtype(arr.dtype, np.floating):
        if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            bad = arr[~(np.isfinite(arr) & (arr == np.round(arr)))].ravel()[0]
            raise HmmgaitError(f"{name} must be integer-valued, got {bad!r}")
        arr = arr.astype(np.int64)
    return arr.astype(np.int64, copy=False), arr.ndim == 0


def _check_range(arr: np.ndarray, lo: int, hi: int, name: str) -> None:
    bad = (arr < lo) | (arr > hi)
    if np.any(bad):
        raise HmmgaitError(f"{name} must be in {lo}…{hi}, got {int(arr[bad].ravel()[0])}")


def _out(arr: np.ndarray, scalar: bool):
    return int(arr) if scalar else arr


def _circular_distance(a, b, n: int, what: str):
    """Circular distance between 1-based indices on 1…n (0…n // 2)."""
    xa, sa = _as_int_array(a, f"{what} a")
    xb, sb = _as_int_array(b, f"{what} b")
    _check_range(xa, 1, n, f"{what} a")
    _check_range(xb, 1, n, f"{what} b")
    d = np.abs(xa - xb) % n
    return _out(np.minimum(d, n - d), sa and sb)


@dataclass(frozen=True)
class StateSpace:
    """Poses × viewpoints, the successor table and the transitional-error metric.

    Parameters
    ----------
    n_poses, n_views : int
        Number of gait poses and of viewpoint bins (the paper: 8 and 8).
    """

    n_poses: int = 8
    n_views: int = 8

    def __post_init__(self):
        for name in ("n_poses", "n_views"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 3:
                raise HmmgaitError(f"{name} must be an integer ≥ 3 (the graph needs "
                                 f"distinct ⊞1 and ⊟1), got {v!r}")

    # ------------------------------------------------------------------ sizes
    @property
    def n_states(self) -> int:
        return self.n_poses * self.n_views

    # ---------------------------------------------------------- conversions
    def index(self, pose, view):
        """State index (0-based) of 1-based ``pose`` and ``view``."""
        p, ps = _as_int_array(pose, "pose")
        v, vs = _as_int_array(view, "view")
        _check_range(p, 1, self.n_poses, "pose")
        _check_range(v, 1, self.n_views, "view")
        if not (ps and vs) and p.shape != v.shape and p.ndim and v.ndim:
            raise HmmgaitError(f"pose and view must have the same shape, got {p.shape} and {v.shape}")
        return _out(self.n_poses * (v - 1) + (p - 1), ps and vs)

    def check_state(self, state, name: str = "state"):
        """Validate 0-based state indices; return them as int / int64 array."""
        s, scalar = _as_int_array(state, name)
        _check_range(s, 0, self.n_states - 1, name)
        return _out(s, scalar)

    def pose(self, state):
        """1-based pose of a state."""
        s, scalar = _as_int_array(self.check_state(state), "state")
        return _out(s % self.n_poses + 1, scalar)

    def view(self, state):
        """1-based viewpoint of a state."""
        s, scalar = _as_int_array(self.check_state(state), "state")
        return _out(s // self.n_poses + 1, scalar)

    def label(self, state):
        """MATLAB label (1-based) of a state: label = state + 1."""
        s, scalar = _as_int_array(self.check_state(state), "state")
        return _out(s + 1, scalar)

    def from_label(self, label):
        """State of a MATLAB label (1…n_states)."""
        lab, scalar = _as_int_array(label, "label")
        _check_range(lab, 1, self.n_states, "label")
        return _out(lab - 1, scalar)

    def name(self, state) -> str:
        """Readable name, e.g. ``"P5V5"`` for state 36 (label 37)."""
        s = self.check_state(state)
        if not isinstance(s, int):
            raise HmmgaitError(f"state must be a single integer for name(), got shape {np.shape(s)}")
        return f"P{self.pose(s)}V{self.view(s)}"

    def from_name(self, name: str) -> int:
        """Inverse of :meth:`name` (``"P5V5"`` → 36)."""
        m = re.fullmatch(r"\s*P(\d+)\s*V(\d+)\s*", str(name), flags=re.IGNORECASE)
        if m is None:
            raise HmmgaitError(f"name must look like 'P5V5', got {name!r}")
        return self.index(int(m.group(1)), int(m.group(2)))

    # -------------------------------------------------------- circular steps
    def pose_plus(self, pose, k: int = 1):
        """P ⊞ k on 1…n_poses (k may be negative: ⊟)."""
        p, scalar = _as_int_array(pose, "pose")
        _check_range(p, 1, self.n_poses, "pose")
        return _out((p - 1 + k) % self.n_poses + 1, scalar)

    def view_plus(self, view, k: int = 1):
        """V ⊞ k on 1…n_views (k may be negative: ⊟)."""
        v, scalar = _as_int_array(view, "view")
        _check_range(v, 1, self.n_views, "view")
        return _out((v - 1 + k) % self.n_views + 1, scalar)

    def pose_distance(self, a, b):
        """Circular distance between 1-based poses (0…n_poses // 2)."""
        return _circular_distance(a, b, self.n_poses, "pose")

    def view_distance(self, a, b):
        """Circular distance between 1-based views (0…n_views // 2)."""
        return _circular_distance(a, b, self.n_views, "view")

    def pose_advance(self, pose_from, pose_to):
        """Forward pose steps from ``pose_from`` to ``pose_to`` (0…n_poses−1)."""
        a, sa = _as_int_array(pose_from, "pose_from")
        b, sb = _as_int_array(pose_to, "pose_to")
        _check_range(a, 1, self.n_poses, "pose_from")
        _check_range(b, 1, self.n_poses, "pose_to")
        return _out((b - a) % self.n_poses, sa and sb)

    # ------------------------------------------------------------- the graph
    @cached_property
    def successors(self) -> np.ndarray:
        """(n_states, 4) int64: successor states in the paper's order (read-only)."""
        s = np.arange(self.n_states)
        p, v = s % self.n_poses + 1, s // self.n_poses + 1
        p1 = p % self.n_poses + 1
        v_minus = (v - 2) % self.n_views + 1
        v_plus = v % self.n_views + 1
        table = np.stack([
            self.index(p, v), self.index(p1, v),
            self.index(p1, v_minus), self.index(p1, v_plus)], axis=1)
        table.setflags(write=False)
        return table

    @cached_property
    def mask(self) -> np.ndarray:
        """(n_states, n_states) bool: ``mask[i, j]`` iff j is a successor of i."""
        m = np.zeros((self.n_states, self.n_states), dtype=bool)
        m[np.arange(self.n_states)[:, None], self.successors] = True
        m.setflags(write=False)
        return m

    @cached_property
    def predecessors(self) -> np.ndarray:
        """(n_states, 4) int64: ``predecessors[j, k]`` is the i with
        ``successors[i, k] == j`` (each state has exactly one per column)."""
        pred = np.empty_like(self.successors)
        for k in range(self.successors.shape[1]):
            pred[self.successors[:, k], k] = np.arange(self.n_states)
        pred.setflags(write=False)
        return pred

    def allowed(self, state_from, state_to):
        """True where ``state_to`` is a successor of ``state_from``."""
        a = self.check_state(state_from, "state_from")
        b = self.check_state(state_to, "state_to")
        out = self.mask[a, b]
        return bool(out) if np.ndim(out) == 0 else out

    def successor_kind(self, state_from, state_to):
        """Column k (0…3) of ``state_to`` among the successors of ``state_from``,
        or −1 where the move is off the graph."""
        a = np.asarray(self.check_state(state_from, "state_from"))
        b = np.asarray(self.check_state(state_to, "state_to"))
        hits = self.successors[a] == b[..., None]
        k = np.where(hits.any(-1), hits.argmax(-1), -1)
        return int(k) if k.ndim == 0 else k

    def path_violations(self, path) -> np.ndarray:
        """Indices t ≥ 1 where ``path[t]`` is not a successor of ``path[t−1]``."""
        p = np.asarray(self.check_state(path, "path"))
        if p.ndim != 1:
            raise HmmgaitError(f"path must be 1-D, got shape {p.shape}")
        if p.size < 2:
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(~self.mask[p[:-1], p[1:]]) + 1


DEFAULT_STATE_SPACE = StateSpace()
