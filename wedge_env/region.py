"""The feasible region of the task distribution: where the fitted textbook is feasible and valid.

The zero-drift fit of :mod:`wedge_env.fit` depends on the slope α and u = L*/V*² only, and
at every slope from about 5.5° up its feasible u (within the default v2 action limits, the
lean limit, the leg geometry and the cutting floor, :func:`wedge_env.fit_table.feasibility`)
is one interval.  :data:`REGION_FILE` (package data) holds the band [u_min(α), u_max(α)] at
0.25° slope nodes:

- ``u_min_fit`` and ``u_max``: the fit's feasible interval, each end moved inward by
  :data:`MARGIN_U` (so that the band read by linear interpolation in α stays inside the
  feasible set; tests/env/test_region.py checks this on a fine lattice and regenerates
  nodes from the fit table);
- ``u_min``: ``u_min_fit`` raised to where the fitted textbook, rolled out in the env, is
  valid (v2's measure) on at least ``valid_goal`` (99 %) of the steps at the shortest turn
  ``valid_from_length`` (4 m): near the lean limit the fit's turns are sharp, and at the
  same u a shorter (slower) turn has a smaller radius against the skis' fixed length, so
  more reversed side-slip (:func:`wedge_env.training.feasibility.valid_lower_ends`).

Regenerate it with ``python -m wedge_env.training.fit_map --region
wedge_env/feasible_region.json``.  :func:`inside` and :func:`first_feasible` take the array
namespace ``xp`` (NumPy or ``jax.numpy``), so the draw of
:func:`wedge_env.task.draw_reset_values` also traces under JAX (:mod:`wedge_env.jax_env`).
This module imports nothing of the task: the band holds for the settings
:data:`Region.limits` names, which :class:`~wedge_env.task.TaskParams` checks when
``feasible_tasks`` is on.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
from importlib import resources
from typing import Any, NamedTuple

import numpy as np

from wedge_env.params import DEG

#: The package data file of the band (JSON, in the wheel).
REGION_FILE = "feasible_region.json"
#: How far [s²/m] each end of the band is moved inward from the feasible set's boundary.
MARGIN_U = 0.005
#: Candidate tasks drawn per reset when ``feasible_tasks`` is on: a fixed number, so that
#: every env of a batch makes the same draws (the scalar and vector envs stay identical).
CANDIDATES = 32
#: Points per axis of the lattice on which :func:`central_task` looks for the fallback.
CENTRAL_POINTS = 21


class Region(NamedTuple):
    """The band: slope nodes [°] and the feasible u = L*/V*² [s²/m] at each, and the
    settings (env kwargs, their units) that it was computed for."""

    slopes_deg: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    limits: dict[str, Any]


#: The settings (env kwarg -> TaskParams field) the band depends on, angles in degrees.
SETTINGS = {"task_version": "version", "action_mode": "action_mode",
            "max_attack_deg": "max_attack", "max_edge_deg": "max_edge",
            "max_lean_deg": "max_lean", "target_amplitude_deg": "target_amplitude",
            "min_cutting_mu": "min_cutting_mu"}  # fmt: skip


def settings_of(params: Any) -> dict[str, Any]:
    """The :data:`SETTINGS` of a :class:`~wedge_env.task.TaskParams` (kwarg units; a drawn
    β* as its [low, high] range)."""
    out = {}
    for kwarg, name in SETTINGS.items():
        value = params.setting(name)
        if kwarg.endswith("_deg"):
            value = (round(math.degrees(value), 9) if not isinstance(value, tuple)
                     else [round(math.degrees(v), 9) for v in value])  # fmt: skip
        out[kwarg] = value
    return out


def region_mismatch(params: Any, region: Region | None = None) -> list[str]:
    """The settings of ``params`` that differ from those the band was computed for, as
    ``"max_lean_deg = 30 (the band's: 33.4)"``; empty: the band holds for ``params``."""
    r = shipped_region() if region is None else region
    own = settings_of(params)
    return [f"{k} = {own[k]!r} (the band's: {v!r})" for k, v in r.limits.items() if k in own
            and not (own[k] == v or (isinstance(v, float) and isinstance(own[k], float)
                                    and math.isclose(own[k], v, rel_tol=1e-9)))]  # fmt: skip


def region_payload(slopes: list[float], u_min: list[float], u_max: list[float],
                   limits: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    """The region file's content."""
    return {"margin_u": MARGIN_U, "limits": limits, "slopes_deg": list(slopes),
            "u_min": list(u_min), "u_max": list(u_max)}  # fmt: skip


def region_of(payload: dict[str, Any]) -> Region:
    """A :class:`Region` from the file's content; its slope nodes must be equally spaced."""
    arrays = [np.asarray(payload[k], dtype=np.float64) for k in ("slopes_deg", "u_min", "u_max")]
    steps = np.diff(arrays[0])
    if len(arrays[0]) < 2 or not np.allclose(steps, steps[0], rtol=0, atol=1e-9) or steps[0] <= 0:
        raise ValueError("feasible region: the slope nodes must be increasing, equally spaced")
    return Region(*arrays, dict(payload["limits"]))


@functools.lru_cache(maxsize=1)
def shipped_region() -> Region:
    """The band shipped with the package (:data:`REGION_FILE`)."""
    text = resources.files("wedge_env").joinpath(REGION_FILE).read_text(encoding="utf-8")
    return region_of(json.loads(text))


def inside(slope: Any, speed: Any, length: Any, xp: Any, region: Region | None = None) -> Any:
    """Whether each task (slope α [rad], V* [m/s], L* [m]; arrays) lies in the band:
    u_min(α) ≤ L*/V*² ≤ u_max(α), the ends interpolated linearly in α between the (equally
    spaced) nodes; a slope outside the nodes is outside.  Spelled with ``take`` on the node
    index rather than ``interp`` (a search): a third of the cost under JAX."""
    r = shipped_region() if region is None else region
    last = len(r.slopes_deg) - 1
    x = (slope / DEG - r.slopes_deg[0]) / (r.slopes_deg[1] - r.slopes_deg[0])
    i = xp.clip(xp.floor(x), 0, last - 1)
    w = x - i
    i = i.astype(xp.int32)
    lo, hi = (xp.asarray(nodes) for nodes in (r.u_min, r.u_max))
    u_lo = xp.take(lo, i) * (1.0 - w) + xp.take(lo, i + 1) * w
    u_hi = xp.take(hi, i) * (1.0 - w) + xp.take(hi, i + 1) * w
    u = length / (speed * speed)
    return (x >= 0) & (x <= last) & (u_lo <= u) & (u <= u_hi)


def first_inside(slope: Any, speed: Any, length: Any, xp: Any) -> tuple[Any, tuple[Any, ...]]:
    """Per env, whether any of K candidate tasks (α, V*, L*: arrays of shape (K, ...), the
    envs after the candidates) lies :func:`inside` the band, and the first that does (the
    first candidate where none does)."""
    stacked = (slope, speed, length)
    ok = inside(*stacked, xp)
    pick = xp.argmax(ok, axis=0)[None]
    return xp.any(ok, axis=0), tuple(xp.take_along_axis(s, pick, axis=0)[0] for s in stacked)


def first_feasible(slope: Any, speed: Any, length: Any, fallback: Any,
                   xp: Any) -> tuple[Any, Any, Any]:  # fmt: skip
    """Per env, the first of K candidate tasks (:func:`first_inside`) inside the band, else
    ``fallback`` (a task, or per-env arrays of one)."""
    found, picked = first_inside(slope, speed, length, xp)
    return tuple(xp.where(found, p, f) for p, f in zip(picked, fallback, strict=True))


@functools.lru_cache(maxsize=64)
def central_task(box: tuple[tuple[float, float], ...]) -> tuple[float, float, float] | None:
    """The task of the box ((α, V*, L*) ranges, SI units) nearest its centre (in units of
    each range) on a :data:`CENTRAL_POINTS`³ lattice that lies in the band; None: the box
    holds none (the fallback of a draw whose candidates all fall outside)."""
    axes = [np.linspace(lo, hi, CENTRAL_POINTS) for lo, hi in box]
    points = np.array(list(itertools.product(*axes)))
    ok = inside(points[:, 0], points[:, 1], points[:, 2], np)
    if not ok.any():
        return None
    spans = np.array([max(hi - lo, 1e-12) for lo, hi in box])
    centre = np.array([(lo + hi) / 2 for lo, hi in box])
    distance = np.where(ok, np.linalg.norm((points - centre) / spans, axis=1), np.inf)
    return tuple(float(v) for v in points[int(np.argmin(distance))])


__all__ = ["CANDIDATES", "MARGIN_U", "REGION_FILE", "SETTINGS", "Region", "central_task",
           "first_feasible", "first_inside", "inside", "region_mismatch", "region_of",
           "region_payload", "settings_of", "shipped_region"]  # fmt: skip
