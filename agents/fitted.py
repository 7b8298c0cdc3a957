"""The textbook control functions with (γ_w, κ) fitted to a target turn (issue 8, item 4).

The paper's controls (Eqs. 22–34) at κ = 1.67, γ_w = 20° speed up by 1.16 % per turn on
the 7° slope.  :func:`fit_textbook` picks the wedge angle γ_w (Eq. 22) and the edging
factor κ (Ψ_m = κ γ_w, Eq. 29), keeping β_m and A_0 (Eq. 32), so that one turn of the
β-reference solution (:func:`wedge_env.reference.solve_reference`, Eqs. 15–18) at the
slope α

* ends at the speed it started with (zero drift: V_end = V_start = V*, Eq. 15), and
* advances Δx = L* down the fall line (Eq. 17).

A steady turn starts (and ends) at V* at β = ∓0.9999 β_m, the reference's turn boundary;
the time-mean speed over the turn is reported as ``v_mean``.

## Scaling

Eq. 15, dV/dβ = V G/F, is linear in V and G, F depend on β only, so V_end/V_start does
not depend on V_start; Eqs. 16–17 then give t ∝ V_start and x ∝ V_start², and so does
R = V/|β̇| = V²/(g|F|) (Eqs. 12, 39).  The fit therefore depends on α, β_m, A_0 and
L*/V*² only: every turn is solved at V_start = 1 m/s and scaled, and fits are cached on
those keys.

## Root finding

For a given γ_w the drift falls monotonically with κ: at the smallest κ that Eq. 31
allows (A_m = 0) the skier usually gains speed ×4–7 per turn, at larger κ the edges brake
(Eq. 37).  The zero-drift κ is found by ``brentq`` on ln(V_end/V_start) between that bound
and κ_max = max_edge/γ_w, in a 1 % bracket around the Ψ_m interpolated from the wedges
already solved where that bracket holds.  Along this zero-drift curve Δx grows with γ_w
(Ψ_m = κ γ_w falls), so a second ``brentq`` on γ_w ∈ [γ_edge, max_wedge] gives Δx = L*,
where γ_edge is the wedge at which the zero-drift Ψ_m reaches max_edge (itself a
``brentq`` on γ_w at Ψ_m = max_edge).  A first fit costs about 40 single-turn solves
(≈ 2.5 s), a further L* on a known slope about 20.

## Zero drift is neutral: the speed trim

Because V_end/V_start does not depend on V_start, a zero-drift turn keeps whatever speed
it starts with: a run that reaches the turn boundary slower than V* stays slower, and its
turns shorter by (V/V*)² (Eq. 17).  In WedgeTurn-v1 the first, partial turn from a
random β0 and the symmetric-wedge stance at reset (with v1's rate limits) costs 1–5 % of
speed, so the untrimmed policy ran at ≈ 2.95 m/s with ≈ 4.2 m turns.

:class:`FittedTextbookPolicy` therefore trims the edging.  The fit's own reference turn
gives the speed profile u(s) = V(β)/V_start over s = d β/β_m ∈ [−0.9999, 0.9999] (d the
turn direction; :meth:`TextbookFit.speed_profile`, tabulated once per fit and read with
``np.interp``).  It is scale-free, since Eq. 15 is linear in V: a turn on the fitted
controls that starts at V* runs at V* u(s).  From the observation alone (V, V* = V −
speed_error, β, d) each step has the speed error against that profile,

    e = (V − V* u(d β/β_m)) / V*,

and the policy edges with

    κ_eff = κ (1 + gain e),   Ψ_m = κ_eff γ_w   (Eq. 29),

so a skier who is too fast edges more and brakes more (μ_eff of Eq. 37 grows with tan Ψ,
dV/dt = g G, Eqs. 10, 19) and one who is too slow edges less.  A_m of Eq. 31 is
recomputed with κ_eff (TextbookPolicy evaluates Eqs. 22–34 and its phase look-ahead with
the trimmed :class:`~wedge_env.params.ControlParams`), so the load condition of Eq. 30,
which makes F(±β_m) = 0 (Eq. 21), still holds and every trimmed turn still ends at β_m.
On the profile e = 0 and the controls are exactly the fitted ones, so the fitted turn
(V* at every boundary, Δx = L*) is the trim's equilibrium.  Off it, a speed ratio
c = V/(V* u) ≠ 1 gives e ≈ c − 1 and a per-turn drift of about −gain·S·(c − 1), where
S = −∂ln(V_end/V_start)/∂ln κ ≈ 0.5 (5°) … 1.05 (11°) at L* = 4.5 m, V* = 3 m/s.  κ_eff
is clipped to [max(κ (1 − MAX_TRIM), κ at A_m = 0), min(κ (1 + MAX_TRIM), max_edge/γ_w)],
so Ψ_m stays inside the action space and ControlParams' limit, and the load share inside
[0, 1].  ``speed_gain=0`` switches the trim off (exactly the untrimmed controls).

The default gain, :data:`SPEED_GAIN` = 4, was tuned on WedgeTurn-v1's defaults (seeds
0–4, random β0): after the first two turns the median Δx is 4.512 m (+0.3 %), the speed at
turn completions drifts by ≤ 0.013 %/turn, every step is valid and the return is ≈ 111
(untrimmed: 4.20 m, ≈ 104).  Slopes 5–10° reach L* within 0.6 %; 11° (a fit at the 30°
wedge limit) holds V* with its 4.43 m turns.  Gains 2–8 all meet these targets; larger
ones converge faster but made rare invalid steps when the episode starts far above V*.
The env samples a turn's end (``turn_dx``, and the speed then) on the step where β
reverses or reaches 0.9999 β*, so a change of the peak by a thousandth of a degree moves
it by one step: single turns show a ±1-step jitter (≈ 1 % in Δx, ≈ 0.35 % in speed) that
the trim does not see and that is no drift.

## Where no fit exists

:func:`fit_textbook` does not raise; it returns ``ok=False``, a ``reason`` naming the
limit, and the nearest feasible parameters:

* ``wedge limit`` (L* too long for the slope, e.g. 4.5 m at 3 m/s on 12°): γ_w = max_wedge
  with its zero-drift κ; the turn is shorter than L* but holds the speed.
* ``edge limit`` (L* too short): γ_w = γ_edge, Ψ_m = max_edge; the shortest zero-drift turn.
* ``A_m limit`` (L* too long where, as at large β_m, even the least edging that Eq. 31
  allows, A_m = 0, loses speed below max_wedge): the longest zero-drift turn.
* ``edge limit ... speed grows`` (slope too steep to hold V* within the limits):
  γ_w = max_wedge, Ψ_m = max_edge, the most braking the action space allows.
* ``no zero-drift turn`` (the reference turn cannot even be solved at both limits, e.g.
  A_m outside [0, 1] on a very steep slope): both limits, with NaN turn statistics.

:class:`FittedTextbookPolicy` uses these parameters as they are, with its speed trim.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, replace
from typing import Any, NamedTuple

import numpy as np
from scipy.optimize import brentq

from wedge_env.agents.textbook import TextbookPolicy, as_batch, env_task_params
from wedge_env.params import TURN_END_FRACTION, ControlParams, PaperSetup, Slope, a_m
from wedge_env.physics import F, SkiControls, force_coefficients
from wedge_env.reference import TurnFailedError, solve_reference
from wedge_env.task import TaskParams, obs_entry

#: ln(V_end/V_start) reported for a turn that cannot be solved: +CAP where A_m < 0
#: (Eq. 31) or F = 0 inside the turn (too little edging), −CAP where the skier stops.
_LOG_CAP = 50.0
KAPPA_XTOL = 1e-7
WEDGE_XTOL_DEG = 1e-5
#: Relative half-width of the first κ bracket around an interpolated guess.
_GUESS_WIDTH = 0.01
#: Samples per turn of the final solve, for R_min (Eq. 39) and the lean angle.
STATS_SAMPLES = 1001
#: Decimals of the policy's cache keys: the observation is float32 (≈ 1e-7 relative).
KEY_DECIMALS = 3
#: Default gain of the policy's speed trim, κ_eff = κ (1 + gain e) (module docstring),
#: tuned on WedgeTurn-v1's defaults.
SPEED_GAIN = 4.0
#: The trim moves κ by at most this fraction of the fitted κ either way.
MAX_TRIM = 0.5
#: Samples of the reference speed profile u(s) over one turn (Eq. 15).
PROFILE_SAMPLES = 401


@dataclass(frozen=True)
class TextbookFit:
    """A fitted textbook parameter set and the steady turn it produces.

    Attributes:
        slope_deg, target_speed, turn_length, beta_m_deg, a0: the inputs (α [°], V* [m/s],
            L* [m], β_m [°], A_0 of Eq. 32).
        gamma_w_deg: wedge angle γ_w [°] (Eq. 22).
        kappa: edging factor κ, Ψ_m = κ γ_w (Eq. 29).
        drift_per_turn: V_end/V_start − 1 of one turn from V* (Eq. 15).
        dx_per_turn: fall-line advance of that turn [m] (Eq. 17).
        r_min: smallest turn radius R = V/|β̇| in it [m] (Eq. 39).
        max_lean_deg: atan(max |T|) [°], T the turning sum of Eq. 12.
        max_lateral_g: max |F| (Eq. 20), the lateral acceleration V|β̇| = g|F| in g (Eq. 12).
        v_mean: time-mean speed over the turn [m/s]; turn_time: its duration [s] (Eq. 16).
        ok: whether zero drift and Δx = L* were met within the limits.
        reason: "fitted", or which limit prevented the fit (the parameters are then the
            nearest feasible ones, see the module docstring).
    """

    slope_deg: float
    target_speed: float
    turn_length: float
    beta_m_deg: float
    a0: float
    gamma_w_deg: float
    kappa: float
    drift_per_turn: float
    dx_per_turn: float
    r_min: float
    max_lean_deg: float
    max_lateral_g: float
    v_mean: float
    turn_time: float
    ok: bool
    reason: str

    @property
    def psi_m_deg(self) -> float:
        """Leg angle Ψ_m = κ γ_w [°] (Eq. 29)."""
        return self.kappa * self.gamma_w_deg

    def control(self) -> ControlParams:
        return ControlParams.from_deg(self.beta_m_deg, self.gamma_w_deg, self.kappa, self.a0)

    def speed_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """(s, u): the reference speed profile of the fitted turn, u(s) = V(β)/V_start at
        s = d β/β_m ∈ [−0.9999, 0.9999] (d the turn direction, Eq. 15; scale-free, see
        the module docstring), :data:`PROFILE_SAMPLES` samples.  A turn with residual
        drift (a fit at a limit) is scaled by (V_end/V_start)^−(s+0.9999)/1.9998 so that
        u = 1 at both ends; u ≡ 1 where the turn cannot be solved.  Cached; the arrays
        are read-only."""
        return _speed_profile(
            self.slope_deg, self.beta_m_deg, self.gamma_w_deg, self.kappa, self.a0
        )

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "psi_m_deg": self.psi_m_deg}


class _TurnStats(NamedTuple):
    """One turn from V_start = 1 m/s; every length and time scales as in the docstring."""

    drift: float
    dx: float
    r_min: float
    max_lean_deg: float
    max_lateral_g: float
    v_mean: float
    turn_time: float


def _setup(alpha_deg: float, beta_m_deg: float, gamma_w_deg: float, kappa: float, a0: float):
    return PaperSetup.paper(alpha_deg, beta_m_deg, gamma_w_deg, kappa, a0, v0=1.0)


@functools.lru_cache(maxsize=1 << 16)
def _unit_turn(
    alpha_deg: float, beta_m_deg: float, gamma_w_deg: float, kappa: float, a0: float
) -> tuple[float, float]:
    """(ln(V_end/V_start), Δx [m at 1 m/s]) of one reference turn (Eqs. 15, 17)."""
    try:
        sol = solve_reference(_setup(alpha_deg, beta_m_deg, gamma_w_deg, kappa, a0), 1, 2)
    except ValueError:  # PaperSetup: A_m of Eq. 31 below 0, too little edging
        return _LOG_CAP, math.nan
    except TurnFailedError as err:
        return (-_LOG_CAP if "speed falls" in err.reason else _LOG_CAP), math.nan
    return math.log(sol["v"][-1]), float(sol["x"][-1])


def _turn_stats(
    alpha_deg: float, beta_m_deg: float, gamma_w_deg: float, kappa: float, a0: float
) -> _TurnStats:
    """Drift, Δx, R_min (Eq. 39), lean atan(max|T|) (Eq. 12), max |F| (Eq. 20), mean speed
    and duration of one turn from 1 m/s; NaN where the turn cannot be solved."""
    try:
        sol = solve_reference(
            _setup(alpha_deg, beta_m_deg, gamma_w_deg, kappa, a0), 1, STATS_SAMPLES
        )
    except (ValueError, TurnFailedError):
        return _TurnStats(*([math.nan] * 7))
    controls = SkiControls(
        *(sol[c] for c in ("load_left", "gamma_left", "gamma_right", "psi_left", "psi_right"))
    )
    _, turn = force_coefficients(controls)
    t, v = sol["t"], sol["v"]
    duration = float(t[-1] - t[0])
    return _TurnStats(
        drift=float(v[-1] / v[0] - 1.0),
        dx=float(sol["x"][-1] - sol["x"][0]),
        r_min=float(np.min(sol["r"])),
        max_lean_deg=math.degrees(math.atan(float(np.max(np.abs(turn))))),
        max_lateral_g=float(np.max(np.abs(F(math.radians(alpha_deg), sol["beta"], turn)))),
        v_mean=float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)) / duration),
        turn_time=duration,
    )


@functools.lru_cache(maxsize=1024)
def _speed_profile(
    alpha_deg: float, beta_m_deg: float, gamma_w_deg: float, kappa: float, a0: float
) -> tuple[np.ndarray, np.ndarray]:
    """(s, u) of one left turn from 1 m/s (see :meth:`TextbookFit.speed_profile`)."""
    try:
        sol = solve_reference(
            _setup(alpha_deg, beta_m_deg, gamma_w_deg, kappa, a0), 1, PROFILE_SAMPLES
        )
        s = np.asarray(sol["beta"]) / math.radians(beta_m_deg)  # a left turn: d = +1
        u = np.asarray(sol["v"], dtype=np.float64) / float(sol["v"][0])
        # Close the profile (u = 1 at both ends) where the fit could not reach zero drift
        # (a no-op for a zero-drift fit): the trim then still aims at V* at every boundary.
        u = u * u[-1] ** (-(s - s[0]) / (s[-1] - s[0]))
    except (ValueError, TurnFailedError):
        s, u = np.array([-TURN_END_FRACTION, TURN_END_FRACTION]), np.ones(2)
    s.setflags(write=False)
    u.setflags(write=False)
    return s, u


#: Marks of a wedge without a zero-drift κ: the speed grows even at κ γ_w = max_edge
#: ("edge"), or decays even at the least κ that Eq. 31 allows, A_m = 0 ("decay").
EDGE, DECAY = "edge", "decay"


class _ZeroDriftCurve:
    """Zero-drift turns along γ_w for one (α, β_m, A_0, max_edge), memoised, at 1 m/s.

    In γ_w the curve runs from γ_edge, below which even Ψ_m = max_edge cannot hold the
    speed, up to γ_decay (often beyond any wedge limit), above which even the least edging
    that Eq. 31 allows loses speed.
    """

    def __init__(self, alpha_deg: float, beta_m_deg: float, a0: float, max_edge_deg: float):
        self.args = (alpha_deg, beta_m_deg, a0)
        self.max_edge_deg = max_edge_deg
        #: γ_w [°] -> (κ, Δx) of the zero-drift turn, or EDGE / DECAY.
        self.points: dict[float, tuple[float, float] | str] = {}
        self._bounds: dict[str, float | None] = {}

    def log_ratio(self, gamma_w_deg: float, kappa: float) -> float:
        return _unit_turn(self.args[0], self.args[1], gamma_w_deg, kappa, self.args[2])[0]

    def dx(self, gamma_w_deg: float, kappa: float) -> float:
        return _unit_turn(self.args[0], self.args[1], gamma_w_deg, kappa, self.args[2])[1]

    def kappa_max(self, gamma_w_deg: float) -> float:
        return self.max_edge_deg / gamma_w_deg

    def kappa_min(self, gamma_w_deg: float) -> float | None:
        """The κ at which A_m (Eq. 31) = 0, just inside (PaperSetup refuses A_m < 0); None
        when A_m < 0 even at κ_max."""
        alpha, beta_m, a0 = self.args
        g, k_max = math.radians(gamma_w_deg), self.kappa_max(gamma_w_deg)

        def am(kappa: float) -> float:
            return a_m(math.radians(alpha), ControlParams(math.radians(beta_m), g, kappa, a0))

        if am(k_max) <= 0.0:
            return None
        # Eq. 31: A_m -> -inf as κ -> 0 and grows with κ.
        return min(brentq(am, 1e-9 * k_max, k_max, xtol=1e-14) * (1.0 + 1e-7), k_max)

    def point(self, gamma_w_deg: float) -> tuple[float, float] | str:
        """(zero-drift κ, Δx) at γ_w, or EDGE / DECAY."""
        if gamma_w_deg not in self.points:
            self.points[gamma_w_deg] = self._solve_point(gamma_w_deg)
        return self.points[gamma_w_deg]

    def _solve_point(self, gamma_w_deg: float) -> tuple[float, float] | str:
        def f(kappa: float) -> float:  # falls with κ
            return self.log_ratio(gamma_w_deg, kappa)

        k_max = self.kappa_max(gamma_w_deg)
        k_lo, k_hi = None, k_max
        guess = self._guess_psi(gamma_w_deg)
        if guess is not None:  # a tight bracket around the interpolated Ψ_m
            k_guess = min(guess / gamma_w_deg, k_max)
            a, b = k_guess * (1.0 - _GUESS_WIDTH), min(k_guess * (1.0 + _GUESS_WIDTH), k_max)
            if f(b) > 0.0:
                k_lo = b
            elif f(a) < 0.0:
                k_hi = a
            else:
                k_lo, k_hi = a, b
        if k_hi == k_max and f(k_max) > 0.0:
            return EDGE
        if k_lo is None:
            k_lo = self.kappa_min(gamma_w_deg)
            if k_lo is None:
                return EDGE
            if f(k_lo) < 0.0:
                return DECAY
        kappa = brentq(f, k_lo, k_hi, xtol=KAPPA_XTOL)
        return kappa, self.dx(gamma_w_deg, kappa)

    def _guess_psi(self, gamma_w_deg: float) -> float | None:
        """Ψ_m [°] interpolated linearly between the nearest known zero-drift points."""
        known = sorted((g, p[0] * g) for g, p in self.points.items() if not isinstance(p, str))
        if not known:
            return None
        i = int(np.searchsorted([g for g, _ in known], gamma_w_deg))
        if len(known) == 1 or i in (0, len(known)):
            return known[min(i, len(known) - 1)][1]
        (g0, p0), (g1, p1) = known[i - 1], known[i]
        return p0 + (p1 - p0) * (gamma_w_deg - g0) / (g1 - g0)

    def bound(self, side: str, start_deg: float) -> float | None:
        """γ_edge (side EDGE) or γ_decay (DECAY) below ``start_deg``, a wedge on the far side
        of it: brentq on γ_w of ln(V_end/V_start) at κ = κ_max resp. κ_min, which falls with
        γ_w (a wider wedge brakes more, Eq. 37).  Its point is stored; None when no
        boundary lies above start/4096."""
        if side not in self._bounds:

            def kappa(g: float) -> float | None:
                return self.kappa_max(g) if side == EDGE else self.kappa_min(g)

            def h(g: float) -> float:
                k = kappa(g)
                return _LOG_CAP if k is None else self.log_ratio(g, k)

            lo, found = start_deg, None
            for _ in range(12):
                lo *= 0.5
                if h(lo) > 0.0:
                    found = brentq(h, lo, 2.0 * lo, xtol=WEDGE_XTOL_DEG)
                    break
            if found is not None:
                k = kappa(found)
                self.points[found] = (k, self.dx(found, k))  # drift 0 to the brentq tolerance
            self._bounds[side] = found
        return self._bounds[side]


@functools.lru_cache(maxsize=256)
def _curve(alpha_deg: float, beta_m_deg: float, a0: float, max_edge_deg: float):
    return _ZeroDriftCurve(alpha_deg, beta_m_deg, a0, max_edge_deg)


@functools.lru_cache(maxsize=4096)
def _fit_unit(
    alpha_deg: float,
    beta_m_deg: float,
    a0: float,
    length: float,
    max_wedge_deg: float,
    max_edge_deg: float,
) -> tuple[float, float, str, _TurnStats]:
    """(γ_w [°], κ, status, stats at 1 m/s) for a turn of Δx = ``length`` at 1 m/s; status
    "ok", "wedge", "decay", "edge", "speed" or "none" (see :func:`fit_textbook`)."""
    curve = _curve(alpha_deg, beta_m_deg, a0, max_edge_deg)
    limits = (max_wedge_deg, max_edge_deg / max_wedge_deg)
    g_top, top = max_wedge_deg, curve.point(max_wedge_deg)
    if top == DECAY:  # the curve ends below the wedge limit
        g_top = curve.bound(DECAY, max_wedge_deg)
        top = EDGE if g_top is None else curve.point(g_top)
    if top == EDGE:
        g, k, status = *limits, "speed"
    elif top[1] < length:
        g, k, status = g_top, top[0], "wedge" if g_top == max_wedge_deg else "decay"
    else:
        g_edge = curve.bound(EDGE, g_top)
        g_bottom = g_top / 4096 if g_edge is None else g_edge  # None: Ψ_m never binds
        bottom = curve.point(g_bottom)
        if isinstance(bottom, str):
            g, k, status = *limits, "none"
        elif bottom[1] > length:
            g, k, status = g_bottom, bottom[0], "edge"
        else:

            def excess(gamma_w_deg: float) -> float:  # Δx grows with γ_w
                p = curve.point(gamma_w_deg)
                return p[1] - length if not isinstance(p, str) else (-1.0 if p == EDGE else 1.0)

            # The tightest bracket among the known points of [γ_bottom, γ_top].
            known = [
                (g, p[1])
                for g, p in curve.points.items()
                if not isinstance(p, str) and g_bottom <= g <= g_top
            ]
            lo = max(g for g, dx in known if dx <= length)
            hi = min(g for g, dx in known if dx >= length and g >= lo)
            g = lo if lo == hi else brentq(excess, lo, hi, xtol=WEDGE_XTOL_DEG)
            p = curve.point(g)
            g, k, status = (g, p[0], "ok") if not isinstance(p, str) else (*limits, "none")
    return g, k, status, _turn_stats(alpha_deg, beta_m_deg, g, k, a0)


def zero_drift_kappa(
    slope_deg: float,
    gamma_w_deg: float,
    beta_m_deg: float = 40.0,
    a0: float = 0.8,
    max_edge_deg: float = 45.0,
) -> float | None:
    """The κ at which a turn with wedge γ_w ends at its start speed (Eq. 15; any V_start),
    or None when there is none: the speed grows even at κγ_w = ``max_edge_deg``, or
    decays even at the least κ that Eq. 31 allows (A_m = 0)."""
    curve = _curve(
        round(float(slope_deg), 9),
        round(float(beta_m_deg), 9),
        round(float(a0), 12),
        round(float(max_edge_deg), 9),
    )
    point = curve.point(round(float(gamma_w_deg), 9))
    return None if isinstance(point, str) else point[0]


def fit_textbook(
    slope_deg: float,
    target_speed: float = 3.0,
    turn_length: float = 4.5,
    beta_m_deg: float = 40.0,
    a0: float = 0.8,
    max_wedge_deg: float = 30.0,
    max_edge_deg: float = 45.0,
) -> TextbookFit:
    """γ_w and κ for zero speed drift and Δx = ``turn_length`` per turn (module docstring).

    Never raises for an unreachable target: the result then has ``ok=False``, a
    ``reason`` naming the limit (γ_w <= ``max_wedge_deg``, κ γ_w <= ``max_edge_deg``) and
    the nearest feasible parameters.  Cached on (α, β_m, A_0, L*/V*², limits).
    """
    for name, value in (("target_speed", target_speed), ("turn_length", turn_length)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    if not 0.0 < max_wedge_deg < 90.0 or not 0.0 < max_edge_deg <= 80.0:
        raise ValueError(
            f"max_wedge_deg must be in (0, 90) and max_edge_deg in (0, 80], got "
            f"{max_wedge_deg!r}, {max_edge_deg!r}"
        )
    Slope.from_deg(slope_deg)  # validates α, β_m and A_0
    ControlParams.from_deg(beta_m_deg, min(20.0, max_wedge_deg), 1.0, a0)
    v2 = target_speed * target_speed
    g, k, status, s = _fit_unit(
        round(float(slope_deg), 9),
        round(float(beta_m_deg), 9),
        round(float(a0), 12),
        round(turn_length / v2, 12),
        round(float(max_wedge_deg), 9),
        round(float(max_edge_deg), 9),
    )
    dx = s.dx * v2
    target = f"a {turn_length:g} m turn at {target_speed:g} m/s on {slope_deg:g}°"
    limits = f"gamma_w = max_wedge = {max_wedge_deg:g}° and kappa*gamma_w = max_edge = "
    limits += f"{max_edge_deg:g}°; using both limits"
    if status == "speed" and not math.isfinite(s.drift):
        status = "none"
    reasons = {
        "ok": "fitted",
        "wedge": f"wedge limit: {target} needs gamma_w > max_wedge = {max_wedge_deg:g}°; "
        f"using gamma_w = {g:g}° with its zero-drift kappa (dx = {dx:.3f} m)",
        "decay": f"A_m limit (Eq. 31): {target} needs gamma_w > {g:.3f}°, where the speed "
        f"decays even at A_m = 0; using the longest zero-drift turn (dx = {dx:.3f} m)",
        "edge": f"edge limit: {target} needs kappa*gamma_w > max_edge = {max_edge_deg:g}°; "
        f"using the shortest zero-drift turn within it (gamma_w = {g:.3f}°, dx = {dx:.3f} m)",
        "speed": f"edge limit: the speed grows ({s.drift:+.2%} per turn) even at {limits}",
        "none": f"no zero-drift turn: the reference turn cannot be solved at {limits}",
    }
    return TextbookFit(
        slope_deg=float(slope_deg),
        target_speed=float(target_speed),
        turn_length=float(turn_length),
        beta_m_deg=float(beta_m_deg),
        a0=float(a0),
        gamma_w_deg=g,
        kappa=k,
        drift_per_turn=s.drift,
        dx_per_turn=dx,
        r_min=s.r_min * v2,
        max_lean_deg=s.max_lean_deg,
        max_lateral_g=s.max_lateral_g,
        v_mean=s.v_mean * target_speed,
        turn_time=s.turn_time * target_speed,
        ok=status == "ok",
        reason=reasons[status],
    )


class _Trim(NamedTuple):
    """What the speed trim of one group needs: the profile u(s) and the bounds of κ_eff."""

    s: np.ndarray
    u: np.ndarray
    kappa_lo: float
    kappa_hi: float


class FittedTextbookPolicy(TextbookPolicy):
    """:class:`TextbookPolicy` with (γ_w, κ) from :func:`fit_textbook` per episode, and a
    speed trim of κ (module docstring, "Zero drift is neutral: the speed trim").

    It reads only the observation: the slope α, the target speed V* = speed − speed_error,
    the target amplitude β* (used as β_m) and ``target_turn_length`` L*; the trim also the
    speed V, β and the turn direction.  Rows with equal (α, β*, V*, L*) share one fit; the
    values are rounded to :data:`KEY_DECIMALS` (degrees, m/s, m) before fitting, so
    float32 noise does not trigger refits.  The first call for a new episode's parameters
    solves the fit (≈ 2.5 s, ≈ 1.3 s for a further L*/V*² on a slope already fitted) and
    its speed profile; later calls hit the cache (≈ 0.5 ms a step in all; a batch of N
    rows with the trim on costs N single-row evaluations, since each row has its own κ).
    Where no fit exists the nearest feasible parameters are used (see
    :func:`fit_textbook`); V* and L* are floored at 0.1, α at 0.1° and β* kept in
    [0.1°, 89.9°].  The fit knows only the env's ``max_attack`` / ``max_edge``; v1's rate
    limits, attack floor and lean limit are not part of it (the trim corrects the speed
    they cost).

    Args:
        params: the env's public task configuration; ``action_mode`` must be "physical"
            (paper mode fixes γ_w and Ψ_m), whose ``max_attack`` / ``max_edge`` bound the fit.
        a0: A_0 of Eq. 32 (not fitted).
        transition: as in :class:`TextbookPolicy`.
        turn_length: a fixed L* [m] instead of the observation's (for observation spaces
            without ``target_turn_length``); None reads the observation.
        speed_gain: gain of the speed trim κ_eff = κ (1 + gain e); 0 switches it off (the
            untrimmed fitted controls).
    """

    def __init__(
        self,
        params: TaskParams,
        a0: float = 0.8,
        transition: str = "lookahead",
        turn_length: float | None = None,
        speed_gain: float = SPEED_GAIN,
    ) -> None:
        params = env_task_params(params)  # an env or its TaskParams
        if params.action_mode != "physical":
            raise ValueError(
                "FittedTextbookPolicy needs action_mode='physical': in 'paper' mode the env "
                "fixes the wedge and leg angles that this policy fits"
            )
        if not (math.isfinite(speed_gain) and speed_gain >= 0.0):
            raise ValueError(f"speed_gain must be a finite number >= 0, got {speed_gain!r}")
        self.max_wedge_deg = math.degrees(params.max_attack)
        self.max_edge_deg = math.degrees(params.max_edge)
        # Placeholder controls inside the limits; every group gets its fitted ones.
        wedge = min(20.0, self.max_wedge_deg)
        super().__init__(params, None, wedge, a0, min(1.67, self.max_edge_deg / wedge), transition)
        names = self.obs_names
        if turn_length is None:
            if "target_turn_length" not in names:
                raise ValueError(
                    "the observation has no 'target_turn_length' entry (a WedgeTurn-v0 env?): "
                    "pass turn_length"
                )
        self.turn_length = turn_length
        self.speed_gain = float(speed_gain)
        self._fitted: dict[tuple[float, ...], ControlParams] = {}
        self._trims: dict[tuple[float, ControlParams], _Trim] = {}

    def fit(self, slope: float, amplitude: float, speed: float, length: float) -> TextbookFit:
        """The fit for one observation's (α [rad], β* [rad], V* [m/s], L* [m])."""
        return fit_textbook(
            round(max(math.degrees(slope), 0.1), KEY_DECIMALS),
            round(max(speed, 0.1), KEY_DECIMALS),
            round(max(length, 0.1), KEY_DECIMALS),
            round(min(max(math.degrees(amplitude), 0.1), 89.9), KEY_DECIMALS),
            self.control.a0,
            self.max_wedge_deg,
            self.max_edge_deg,
        )

    def trimmed_kappa(self, obs: np.ndarray) -> np.ndarray:
        """κ_eff of each row of ``obs`` (N, n): κ_fit (1 + gain e), e the speed error
        against the fitted turn's profile, clipped to the bounds of the module docstring."""
        obs, _ = as_batch(obs, len(self.obs_names))
        keys = self._group_keys(obs)
        return np.array(
            [
                self._kappa_eff(obs[i : i + 1], float(k[0]), self._group_control(k))[0]
                for i, k in enumerate(keys)
            ]
        )

    def _group_keys(self, obs: np.ndarray) -> np.ndarray:
        keys = super()._group_keys(obs)  # (α, β*)
        v_star = np.round(obs_entry(obs, "speed") - obs_entry(obs, "speed_error"), KEY_DECIMALS)
        if self.turn_length is not None:
            length = np.full(len(obs), float(self.turn_length))
        else:
            length = np.round(obs_entry(obs, "target_turn_length"), KEY_DECIMALS)
        return np.column_stack([keys, v_star, length])

    def _group_control(self, key: np.ndarray) -> ControlParams:
        k = tuple(float(v) for v in key)
        control = self._fitted.get(k)
        if control is None:
            fit = self.fit(*k)
            # β_m follows the exact observed amplitude, like TextbookPolicy's.
            control = self._with_amplitude(k[1])
            control = ControlParams(
                control.beta_m, math.radians(fit.gamma_w_deg), fit.kappa, control.a0
            )
            if len(self._fitted) >= 4096:  # one entry per episode: keep it bounded
                self._fitted.clear()
                self._trims.clear()
            self._fitted[k] = control
            if (k[0], control) not in self._trims:
                self._trims[k[0], control] = _Trim(
                    *fit.speed_profile(), *self._kappa_bounds(k[0], control)
                )
        return control

    def _kappa_bounds(self, alpha: float, control: ControlParams) -> tuple[float, float]:
        """(lo, hi) of κ_eff: κ (1 ∓ MAX_TRIM), hi <= max_edge/γ_w (the action space and
        ControlParams' Ψ_m <= 80°), lo >= the κ at which A_m of Eq. 31 reaches 0."""
        k, g = control.kappa, control.gamma_w
        hi = min(k * (1.0 + MAX_TRIM), min(self.params.max_edge, math.radians(80.0)) / g)
        lo = k * (1.0 - MAX_TRIM)

        def am(kappa: float) -> float:
            return a_m(alpha, replace(control, kappa=kappa))

        if am(lo) < 0.0:  # A_m grows with κ (Eq. 31)
            lo = brentq(am, lo, k, xtol=1e-14) * (1.0 + 1e-7) if am(k) > 0.0 else k
        return min(lo, k), max(hi, k)

    def _kappa_eff(self, obs: np.ndarray, alpha: float, control: ControlParams) -> np.ndarray:
        """κ_eff = κ (1 + gain e), e = (V − V* u(d β/β_m))/V*, clipped (module docstring)."""
        trim = self._trims[alpha, control]
        v = obs_entry(obs, "speed")
        v_star = np.maximum(v - obs_entry(obs, "speed_error"), 0.1)
        sin_beta, cos_beta, direction = (
            obs_entry(obs, n) for n in ("sin_beta", "cos_beta", "turn_direction")
        )
        beta = np.arctan2(sin_beta, cos_beta)
        d = np.where(direction >= 0.0, 1.0, -1.0)
        u = np.interp(d * beta / control.beta_m, trim.s, trim.u)
        error = (v - v_star * u) / v_star
        kappa = control.kappa * (1.0 + self.speed_gain * error)
        return np.clip(kappa, trim.kappa_lo, trim.kappa_hi)

    def _controls(self, obs: np.ndarray, alpha: float, control: ControlParams) -> SkiControls:
        if self.speed_gain == 0.0:
            return super()._controls(obs, alpha, control)
        kappas = self._kappa_eff(obs, alpha, control)
        rows = [
            super(FittedTextbookPolicy, self)._controls(
                obs[i : i + 1], alpha, replace(control, kappa=float(k))
            )
            for i, k in enumerate(kappas)
        ]
        if len(rows) == 1:
            return rows[0]
        return SkiControls(
            *(np.concatenate([np.atleast_1d(r[j]) for r in rows]) for j in range(len(rows[0])))
        )


__all__ = ["FittedTextbookPolicy", "TextbookFit", "fit_textbook", "zero_drift_kappa"]
