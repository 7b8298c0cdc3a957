"""β-parameterised reference solver of Eqs. 15–18, turn by turn (Section 3).

Each turn integrates (V, t, x, y) over β with scipy's ``solve_ivp`` from ∓0.9999 β_m to
±0.9999 β_m, using the control functions of that turn; the end of one turn is the start
of the next.  Tolerances: rtol = 1e-10, atol = 1e-12 (DOP853), tight enough that the
solver is an oracle for the time-stepped RK4 (its own error is far below 1e-8).

A turn that cannot finish raises :class:`TurnFailedError` naming the turn and β: F = 0
inside (−β_m, β_m) means a stationary traverse (β never reaches β_m), and V → 0 means the
skier stops.  Both are detected as terminal events, so the solver never hangs and never
returns NaN.  A turn lasting longer than :data:`T_TURN_MAX` also counts as a stationary
traverse: where F → 0 only asymptotically, t and V would otherwise grow until they overflow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from wedge_env.control_functions import control_functions
from wedge_env.params import GRAVITY, TURN_END_FRACTION, PaperSetup
from wedge_env.physics import F, G, curvature_radius, force_coefficients

RTOL = 1e-10
ATOL = 1e-12
#: A turn whose speed falls below this [m/s] is reported as stopped.
V_STOP = 1e-2
#: |F| below this inside a turn counts as a stationary traverse (Eq. 35 with K = 0).
F_STATIONARY = 1e-9
#: A turn lasting longer than this [s] counts as a stationary traverse.  Where F → 0 only
#: asymptotically (F ∝ β − β*), dt/dβ ∝ 1/F is not integrable and t, V grow without bound
#: while F stays above F_STATIONARY.  The paper's turns last about 1.7 s: an hour-long
#: "turn" is a traverse.
T_TURN_MAX = 3600.0

COLUMNS = (
    "turn",
    "beta",
    "t",
    "x",
    "y",
    "v",
    "load_left",
    "gamma_left",
    "gamma_right",
    "psi_left",
    "psi_right",
    "mu_eff",
    "r",
)


class TurnFailedError(RuntimeError):
    """A turn of the reference solution could not be completed."""

    def __init__(self, turn: int, beta: float, reason: str):
        self.turn, self.beta, self.reason = turn, beta, reason
        super().__init__(f"turn {turn} cannot finish at beta = {math.degrees(beta):.4f}°: {reason}")


@dataclass(frozen=True)
class ReferenceSolution:
    """Samples of a reference run, one array per column of :data:`COLUMNS`.

    ``turn`` counts from 0; even turns are left turns (β increasing) when the run starts
    at −β_m.  Angles in radians, SI units.
    """

    data: dict[str, np.ndarray]
    setup: PaperSetup

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    def __len__(self) -> int:
        return len(self.data["t"])

    def turn_records(self) -> list[dict[str, float]]:
        """One record per turn: end time and position, speed and μ_eff range, minimum R."""
        records = []
        for k in np.unique(self.data["turn"]):
            m = self.data["turn"] == k
            records.append(
                {
                    "turn": int(k),
                    "t_end": float(self.data["t"][m][-1]),
                    "x_end": float(self.data["x"][m][-1]),
                    "y_end": float(self.data["y"][m][-1]),
                    "v_min": float(self.data["v"][m].min()),
                    "v_max": float(self.data["v"][m].max()),
                    "mu_eff_min": float(self.data["mu_eff"][m].min()),
                    "mu_eff_max": float(self.data["mu_eff"][m].max()),
                    "r_min": float(self.data["r"][m].min()),
                }
            )
        return records


def _turn_rhs(setup: PaperSetup, direction: int, t_start: float = 0.0):
    alpha, control = setup.slope.alpha, setup.control

    def rhs(beta: float, u: np.ndarray) -> list[float]:
        v = u[0]
        mu, turn_coef = force_coefficients(control_functions(beta, direction, control, alpha))
        f = F(alpha, beta, turn_coef)
        return [
            v * G(alpha, beta, mu) / f,  # Eq. (15)
            v / GRAVITY / f,  # Eq. (16)
            v * v / GRAVITY * math.cos(beta) / f,  # Eq. (17)
            v * v / GRAVITY * math.sin(beta) / f,  # Eq. (18)
        ]

    def f_event(beta: float, u: np.ndarray) -> float:
        _, turn_coef = force_coefficients(control_functions(beta, direction, control, alpha))
        return direction * F(alpha, beta, turn_coef) - F_STATIONARY

    def v_event(beta: float, u: np.ndarray) -> float:
        return u[0] - V_STOP

    def t_event(beta: float, u: np.ndarray) -> float:
        return t_start + T_TURN_MAX - u[1]

    f_event.terminal = True  # type: ignore[attr-defined]
    v_event.terminal = True  # type: ignore[attr-defined]
    t_event.terminal = True  # type: ignore[attr-defined]
    return rhs, f_event, v_event, t_event


def _first_zero_of_f(setup: PaperSetup, direction: int, start: float, stop: float) -> float:
    """The first β after ``start`` where direction·F ≤ F_STATIONARY, to 1e-4 of the interval
    (``start`` itself when there is none): the traverse the turn creeps towards."""
    alpha = setup.slope.alpha
    betas = np.linspace(start, stop, 10001)
    _, turn_coef = force_coefficients(
        control_functions(betas, np.full_like(betas, direction), setup.control, alpha)
    )
    hit = np.flatnonzero(direction * F(alpha, betas, turn_coef) <= F_STATIONARY)
    return float(betas[hit[0]]) if hit.size else start


def solve_reference(
    setup: PaperSetup | None = None,
    n_turns: int = 6,
    samples_per_turn: int = 201,
) -> ReferenceSolution:
    """Integrate ``n_turns`` turns of Eqs. 15–18 and return samples of every column.

    The run starts at β0 = setup.initial.beta0 (the paper: −0.9999 β_m), going towards the
    opposite extreme; the first turn is a left turn if β0 < 0.
    """
    setup = setup or PaperSetup.paper()
    if n_turns < 1:
        raise ValueError(f"n_turns must be >= 1, got {n_turns}")
    if samples_per_turn < 2:
        raise ValueError(f"samples_per_turn must be >= 2, got {samples_per_turn}")
    b_end = TURN_END_FRACTION * setup.control.beta_m
    beta0 = setup.initial.beta0
    if not abs(beta0) <= b_end:
        raise ValueError(
            f"initial beta0 = {math.degrees(beta0):.4f}° must lie within ±0.9999 beta_m "
            f"= ±{math.degrees(b_end):.4f}°"
        )
    direction = 1 if beta0 <= 0.0 else -1
    u = np.array([setup.initial.v0, 0.0, setup.initial.x0, setup.initial.y0])
    cols: dict[str, list[np.ndarray]] = {c: [] for c in COLUMNS}
    start = beta0
    for k in range(n_turns):
        stop = direction * b_end
        sol = _integrate_turn(setup, k, direction, start, stop, u, samples_per_turn)
        for name, values in _turn_columns(setup, k, direction, sol).items():
            cols[name].append(values)
        u = sol.y[:, -1].copy()
        start = stop
        direction = -direction
    return ReferenceSolution({c: np.concatenate(cols[c]) for c in COLUMNS}, setup)


def _integrate_turn(
    setup: PaperSetup,
    k: int,
    direction: int,
    start: float,
    stop: float,
    u: np.ndarray,
    samples: int,
) -> Any:
    """``solve_ivp``'s solution of turn ``k`` from β = start to stop, from (V, t, x, y) = u,
    sampled at ``samples`` values of β; raises :class:`TurnFailedError` where it fails."""
    rhs, f_event, v_event, t_event = _turn_rhs(setup, direction, float(u[1]))
    if f_event(start, u) < 0.0:
        raise TurnFailedError(
            k, start, "F has the wrong sign at the turn start: the skier turns the other way"
        )
    sol = solve_ivp(
        rhs,
        (start, stop),
        u,
        method="DOP853",
        t_eval=np.linspace(start, stop, samples),
        rtol=RTOL,
        atol=ATOL,
        events=(f_event, v_event, t_event),
    )
    if sol.status == 1:
        if sol.t_events[1].size:
            raise TurnFailedError(k, float(sol.t_events[1][0]), "the speed falls to zero")
        if sol.t_events[2].size:
            b_cap = float(sol.t_events[2][0])
            raise TurnFailedError(
                k,
                _first_zero_of_f(setup, direction, b_cap, stop),
                f"the turn lasts longer than {T_TURN_MAX:g} s (at beta = "
                f"{math.degrees(b_cap):.4f}°): F -> 0 inside (-beta_m, beta_m), "
                "a stationary traverse is approached",
            )
        raise TurnFailedError(
            k,
            float(sol.t_events[0][0]),
            "F = 0 inside (-beta_m, beta_m): a stationary traverse, beta_m is never reached",
        )
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        raise TurnFailedError(k, float(sol.t[-1]), f"integration failed: {sol.message}")
    return sol


def _turn_columns(setup: PaperSetup, k: int, direction: int, sol: Any) -> dict[str, np.ndarray]:
    """The :data:`COLUMNS` of turn ``k`` at the samples of its solution ``sol``."""
    b = sol.t
    v, t, x, y = sol.y
    alpha = setup.slope.alpha
    ctrl = control_functions(b, np.full_like(b, direction), setup.control, alpha)
    mu, turn_coef = force_coefficients(ctrl)
    beta_dot = GRAVITY * F(alpha, b, turn_coef) / v  # Eq. (12)
    return {
        "turn": np.full(b.shape, k),
        "beta": b,
        "t": t,
        "x": x,
        "y": y,
        "v": v,
        "load_left": np.asarray(ctrl.load_left),
        "gamma_left": ctrl.gamma_left,
        "gamma_right": ctrl.gamma_right,
        "psi_left": ctrl.psi_left,
        "psi_right": ctrl.psi_right,
        "mu_eff": mu,
        "r": curvature_radius(v, beta_dot),
    }
