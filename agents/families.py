"""Parametric rule families for the black-box search of the ceiling (``make audit``).

Each family is an observation-only policy (:class:`~wedge_env.agents.textbook.ObservationPolicy`,
SB3's ``predict``) whose parameters are floats or (N,) arrays, one value per row of a batch:
the search (:mod:`wedge_env.training.audit`) evaluates a whole CMA-ES population × seeds in
one native vector env with one ``predict`` per step.  :data:`FAMILIES` names each family's
parameters and search ranges; :func:`best_known` builds the committed best of a family at a
task (``best_known.json`` beside this module, written by the search).

- :class:`BangBangPolicy`: bang-bang on β with speed feedback.  A constant wedge (its
  outside-ski share of the attack), a fixed load share on the outside ski, outside and
  inside edges, the outside edge trimmed by the speed error, and a switch to the next turn
  a margin before the target amplitude β*.  The commands jump; the env's rate limits ramp
  them (the load at ``max_load_rate``, the edges at ``max_edge_rate``).
- :class:`FreeTextbookPolicy`: the paper's control functions (Eqs. 22–34) with β_m, γ_w,
  κ and A_0 free, A_m of Eq. 31 shifted by a free offset, and κ trimmed by the speed error
  (κ_eff = κ (1 + g (V − V*)/V*), as :class:`~wedge_env.agents.fitted.FittedTextbookPolicy`).

Both switch by themselves and stay stateless.  Let d be the env's turn direction.  Where
the predicted d·β passes the switching angle, they act as the next turn (−d) does.  The
env's tracker flips d where β then reverses, and from there −d is the env's own direction.
β is predicted to the middle of the coming control interval, β + β̇ dt/2 (``beta_dot``
observed, Eq. 12), which removes the zero-order hold's half-step lag.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from typing import Any, NamedTuple

import numpy as np

from wedge_env.agents.textbook import ObservationPolicy, env_task_params
from wedge_env.control_functions import attack_share_left, load_left
from wedge_env.params import TURN_END_FRACTION, balanced_load
from wedge_env.physics import SkiControls
from wedge_env.task import TaskParams, controls_to_action, obs_entry

#: The committed results of the search: family -> task key -> parameters (and provenance).
BEST_KNOWN_FILE = "best_known.json"


class Range(NamedTuple):
    """A family parameter's search range and where the search starts."""

    low: float
    high: float
    start: float
    doc: str


#: A_m of Eq. 31 per row: :func:`balanced_load` takes γ_w and Ψ_m as floats.
_balanced_load = np.vectorize(balanced_load, otypes=[np.float64])


def _predicted_beta(obs: np.ndarray, dt: float) -> np.ndarray:
    """β at the middle of the coming control interval, β + β̇ dt/2 (β̇ of Eq. 12)."""
    beta = np.arctan2(obs_entry(obs, "sin_beta"), obs_entry(obs, "cos_beta"))
    return beta + 0.5 * dt * obs_entry(obs, "beta_dot")


def _acting_direction(obs: np.ndarray, beta: np.ndarray, switch: np.ndarray) -> np.ndarray:
    """The turn the policy acts in: the env's d, or the next turn's −d once d·β ≥ ``switch``."""
    d = np.where(obs_entry(obs, "turn_direction") >= 0.0, 1.0, -1.0)
    return np.where(d * beta >= switch, -d, d)


class _FamilyPolicy(ObservationPolicy):
    """Parameters as floats or (N,) arrays (one per batch row), checked against
    :data:`FAMILIES`' names."""

    family: str

    def __init__(self, params: TaskParams | Any, **values: Any) -> None:
        self.params = env_task_params(params)
        if self.params.action_mode != "physical":
            raise ValueError(f"{type(self).__name__} needs action_mode='physical'")
        names = FAMILIES[self.family]
        unknown = set(values) - set(names)
        missing = set(names) - set(values)
        if unknown or missing:
            raise ValueError(
                f"{self.family}: unknown parameter(s) {sorted(unknown)}, missing "
                f"{sorted(missing)}; the family's parameters are {list(names)}"
            )
        self.values = {k: np.asarray(v, dtype=np.float64) for k, v in values.items()}
        for k, v in self.values.items():
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{self.family}: parameter {k} must be finite, got {v!r}")

    def _value(self, name: str, n: int) -> np.ndarray:
        v = self.values[name]
        if v.ndim and v.shape != (n,):
            raise ValueError(
                f"{self.family}: parameter {name} has {v.shape[0]} values for a batch of {n} rows"
            )
        return np.broadcast_to(v, (n,))


class BangBangPolicy(_FamilyPolicy):
    """Bang-bang on β with speed feedback (see the module docstring; :data:`FAMILIES` lists
    the parameters)."""

    family = "bang_bang"

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        n, p = obs.shape[0], self.params
        v = {k: self._value(k, n) for k in FAMILIES[self.family]}
        beta = _predicted_beta(obs, p.dt)
        switch = obs_entry(obs, "target_amplitude") - np.radians(v["margin_deg"])
        d = _acting_direction(obs, beta, switch)
        wedge = np.radians(v["wedge_deg"])
        att_out = np.clip(v["attack_share"] * wedge, 0.0, p.max_attack)
        att_in = np.clip(wedge - att_out, 0.0, p.max_attack)
        trim = v["speed_gain"] * obs_entry(obs, "speed_error")
        edge_out = np.clip(np.radians(v["outside_edge_deg"] + trim), 0.0, p.max_edge)
        edge_in = np.clip(np.radians(v["inside_edge_deg"]), 0.0, p.max_edge)
        left_outside = d < 0.0  # a right turn: the left ski is the outside ski
        load = np.clip(v["outside_load"], 0.0, 1.0)
        controls = SkiControls(
            load_left=np.where(left_outside, load, 1.0 - load),
            gamma_left=-np.where(left_outside, att_out, att_in),
            gamma_right=np.where(left_outside, att_in, att_out),
            psi_left=np.where(left_outside, edge_out, edge_in),
            psi_right=np.where(left_outside, edge_in, edge_out),
        )
        return controls_to_action(controls, p).T


class FreeTextbookPolicy(_FamilyPolicy):
    """The paper's control functions with free parameters (see the module docstring)."""

    family = "free_textbook"

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        n, p = obs.shape[0], self.params
        v = {k: self._value(k, n) for k in FAMILIES[self.family]}
        beta_m = np.clip(
            obs_entry(obs, "target_amplitude") + np.radians(v["beta_m_offset_deg"]),
            math.radians(1.0),
            math.radians(85.0),
        )
        beta = _predicted_beta(obs, p.dt)
        d = _acting_direction(obs, beta, TURN_END_FRACTION * beta_m)
        gamma_w = np.clip(np.radians(v["wedge_deg"]), math.radians(1.0), p.max_attack)
        speed = obs_entry(obs, "speed")
        target = np.maximum(speed - obs_entry(obs, "speed_error"), p.stop_speed)
        kappa = v["kappa"] * (1.0 + v["speed_gain"] * (speed - target) / target)
        psi_m = np.clip(kappa * gamma_w, math.radians(1.0), p.max_edge)  # Eq. (29)
        alpha = obs_entry(obs, "slope")
        am = _balanced_load(np.tan(alpha), np.sin(beta_m), gamma_w, psi_m) + v["am_shift"]  # Eq. 31
        b = np.clip(beta, -beta_m, beta_m)
        share_l = attack_share_left(b, d, beta_m)  # Eqs. (24, 25)
        share_r = 1.0 - share_l  # Eq. (23)
        controls = SkiControls(
            load_left=np.clip(load_left(b, d, beta_m, v["a0"], am), 0.0, 1.0),  # Eqs. (33, 34)
            gamma_left=-share_l * gamma_w,  # Eq. (22)
            gamma_right=share_r * gamma_w,
            psi_left=share_l * psi_m,  # Eqs. (26, 28)
            psi_right=share_r * psi_m,
        )
        return controls_to_action(controls, p).T


#: family -> parameter -> search range and start.  The bang-bang starts at the env tests'
#: speed-holding turner (agents.scripted.TEST_RULES; the env's own switch at β*, margin 0),
#: the free textbook at the fitted textbook (A_0 = 0.8, β_m = β*, its speed gain 4; the
#: search takes (γ_w, κ) from the fit of each task).
FAMILIES: dict[str, dict[str, Range]] = {
    "bang_bang": {
        "outside_load": Range(0.5, 1.0, 0.8, "load share A_N of the outside ski"),
        "wedge_deg": Range(6.0, 50.0, 24.0, "wedge γ^(r) − γ^(l) [°], held constant"),
        "attack_share": Range(0.5, 1.0, 20.0 / 24.0, "outside ski's share of the wedge"),
        "outside_edge_deg": Range(5.0, 45.0, 22.0, "outside edge Ψ at V = V* [°]"),
        "inside_edge_deg": Range(0.0, 30.0, 3.0, "inside edge Ψ [°]"),
        "margin_deg": Range(-3.0, 8.0, 0.0, "switch where d·β passes β* minus this [°]"),
        "speed_gain": Range(0.0, 60.0, math.degrees(0.5), "outside edge per speed error [°/(m/s)]"),
    },
    "free_textbook": {
        "beta_m_offset_deg": Range(-6.0, 6.0, 0.0, "β_m − β* [°]"),
        "wedge_deg": Range(8.0, 30.0, 21.1, "γ_w [°] (Eq. 22)"),
        "kappa": Range(0.8, 2.6, 1.54, "κ, Ψ_m = κ γ_w (Eq. 29)"),
        "a0": Range(0.5, 1.0, 0.8, "A_0, outside load at the fall line (Eq. 32)"),
        "speed_gain": Range(0.0, 10.0, 4.0, "g of κ_eff = κ (1 + g (V − V*)/V*)"),
        "am_shift": Range(-0.2, 0.2, 0.0, "offset added to A_m of Eq. 31"),
    },
}

#: family -> policy class.
FAMILY_POLICIES: dict[str, type[_FamilyPolicy]] = {
    "bang_bang": BangBangPolicy,
    "free_textbook": FreeTextbookPolicy,
}


def family_policy(family: str, params: TaskParams | Any, **values: Any) -> ObservationPolicy:
    """The policy of ``family`` (a :data:`FAMILIES` key) with parameter ``values``."""
    if family not in FAMILY_POLICIES:
        raise ValueError(f"unknown family {family!r}; known: {sorted(FAMILY_POLICIES)}")
    return FAMILY_POLICIES[family](params, **values)


def task_key(slope_deg: float, target_speed: float, target_turn_length: float) -> str:
    """The key of a task in ``best_known.json``: ``"7deg_3.0mps_4.5m"`` (one decimal, or
    as many as the value needs: ``"10deg_3.45mps_5.0m"``)."""

    def short(x: float) -> str:
        return f"{x:.1f}" if round(x, 1) == x else f"{x:g}"

    return f"{slope_deg:g}deg_{short(target_speed)}mps_{short(target_turn_length)}m"


def load_best_known() -> dict[str, Any]:
    """The committed search results (``best_known.json``; ``make audit`` rewrites it)."""
    text = resources.files("wedge_env.agents").joinpath(BEST_KNOWN_FILE).read_text()
    return json.loads(text)


def default_task_key(params: TaskParams | Any = None) -> str:
    """The :func:`task_key` of an env's task (default: the env's defaults, the paper's task)."""
    p = TaskParams() if params is None else env_task_params(params)
    return task_key(math.degrees(p.slope), p.target_speed, p.target_turn_length)


def best_known(
    family: str, params: TaskParams | Any, task: str | None = None, version: str | None = None
) -> ObservationPolicy:
    """The committed best of ``family`` at ``task`` (a :func:`task_key`; default: the env's
    own task) for task ``version`` (default: the env's); a task or family the search did not
    cover raises ValueError naming those it did.  The parameters are relative to the observed
    task (β*, V*), so a best found at one task runs at any other."""
    p = env_task_params(params)
    task = default_task_key(p) if task is None else task
    version = p.version if version is None else version
    found = load_best_known().get(version, {}).get(family, {})
    if task not in found:
        raise ValueError(
            f"no committed {family} parameters for {version} task {task!r}; "
            f"searched: {sorted(found)} (run `make audit`)"
        )
    return family_policy(family, p, **found[task]["params"])


__all__ = [
    "BEST_KNOWN_FILE",
    "FAMILIES",
    "FAMILY_POLICIES",
    "BangBangPolicy",
    "FreeTextbookPolicy",
    "Range",
    "best_known",
    "default_task_key",
    "family_policy",
    "load_best_known",
    "task_key",
]
