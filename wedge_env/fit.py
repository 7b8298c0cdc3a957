"""The textbook control functions with (γ_w, κ) fitted to a target turn (issue 8, item 4).

The paper's controls (Eqs. 22–34) at κ = 1.67, γ_w = 20° do not hold the speed on the 7°
slope (results/paper/REPRODUCTION.md, row 6).  :func:`fit_textbook` picks the wedge angle
γ_w (Eq. 22) and the edging factor κ (Ψ_m = κ γ_w, Eq. 29), keeping β_m and A_0 (Eq. 32),
so that one turn of the β-reference solution (:func:`wedge_env.reference.solve_reference`,
Eqs. 15–18) at the slope α

* ends at the speed it started with (zero drift: V_end = V_start = V*, Eq. 15), and
* advances Δx = L* down the fall line (Eq. 17).

A steady turn starts (and ends) at V* at β = ∓0.9999 β_m, the reference's turn boundary;
the time-mean speed over the turn is reported as ``v_mean``.  What to fit for is a
:class:`FitTarget`, within the action space's :class:`FitLimits`; the fits over slope ×
L* are mapped in results/fitted_textbook.md (``python -m wedge_env.training.fit_map``).

## Scaling

Eq. 15, dV/dβ = V G/F, is linear in V and G, F depend on β only, so V_end/V_start does
not depend on V_start; Eqs. 16–17 then give t ∝ V_start and x ∝ V_start², and so does
R = V/|β̇| = V²/(g|F|) (Eqs. 12, 39).  The fit therefore depends on α, β_m, A_0 and
L*/V*² only: every turn is solved at V_start = 1 m/s and scaled, and fits are cached on
those keys.

## Root finding

For a given γ_w the drift falls monotonically with κ: at the smallest κ that Eq. 31
allows (A_m = 0) the skier usually gains speed, at larger κ the edges brake (Eq. 37).
The zero-drift κ (:func:`zero_drift_kappa`) is found by ``brentq`` on ln(V_end/V_start)
between that bound and κ_max = max_edge/γ_w, in a 1 % bracket around the Ψ_m interpolated
from the wedges already solved where that bracket holds.  Along this zero-drift curve Δx
grows with γ_w (Ψ_m = κ γ_w falls), so a second ``brentq`` on γ_w ∈ [γ_edge, max_wedge]
gives Δx = L*, where γ_edge is the wedge at which the zero-drift Ψ_m reaches max_edge
(itself a ``brentq`` on γ_w at Ψ_m = max_edge).  A first fit costs a few tens of
single-turn solves, a further L* on a known slope about half as many.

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
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
from scipy.optimize import brentq

from wedge_env.params import PAPER, TURN_END_FRACTION, ControlParams, PaperSetup, Slope, a_m
from wedge_env.physics import F, SkiControls, force_coefficients
from wedge_env.reference import TurnFailedError, solve_reference
from wedge_env.task import TaskParams

#: ln(V_end/V_start) reported for a turn that cannot be solved: +CAP where A_m < 0
#: (Eq. 31) or F = 0 inside the turn (too little edging), −CAP where the skier stops.
_LOG_CAP = 50.0
KAPPA_XTOL = 1e-7
WEDGE_XTOL_DEG = 1e-5
#: Relative half-width of the first κ bracket around an interpolated guess.
_GUESS_WIDTH = 0.01
#: Samples per turn of the final solve, for R_min (Eq. 39) and the lean angle.
STATS_SAMPLES = 1001
#: Samples of the reference speed profile u(s) over one turn (Eq. 15).
PROFILE_SAMPLES = 401
#: The env's default task: its target turn (V*, L*) and action limits are the defaults here.
DEFAULT_TASK = TaskParams()


@dataclass(frozen=True)
class FitTarget:
    """What a fit is for: a steady turn of the textbook controls (Eqs. 22–34) on a slope.

    Attributes:
        slope_deg: slope α [°].
        target_speed: V* [m/s], the speed at every turn boundary (zero drift, Eq. 15).
        turn_length: L* [m], the fall-line advance Δx of one turn (Eq. 17).
        beta_m_deg: turn amplitude β_m [°] (Eqs. 24–34).
        a0: A_0 of Eq. 32, kept (not fitted).
    """

    slope_deg: float
    target_speed: float = DEFAULT_TASK.target_speed
    turn_length: float = DEFAULT_TASK.target_turn_length
    beta_m_deg: float = PAPER.beta_m_deg
    a0: float = PAPER.a0

    def __post_init__(self) -> None:
        for name in ("target_speed", "turn_length"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        Slope.from_deg(self.slope_deg)  # validates α
        # Validates β_m and A_0 (γ_w and κ are what the fit chooses; any valid pair here).
        ControlParams.from_deg(self.beta_m_deg, PAPER.gamma_w_deg, 1.0, self.a0)


@dataclass(frozen=True)
class FitLimits:
    """The action space's bounds on a fit: γ_w <= ``max_wedge_deg`` (Eq. 22) and
    Ψ_m = κ γ_w <= ``max_edge_deg`` (Eq. 29), in degrees."""

    max_wedge_deg: float
    max_edge_deg: float

    def __post_init__(self) -> None:
        if not 0.0 < self.max_wedge_deg < 90.0 or not 0.0 < self.max_edge_deg <= 80.0:
            raise ValueError(
                f"max_wedge_deg must be in (0, 90) and max_edge_deg in (0, 80], got "
                f"{self.max_wedge_deg!r}, {self.max_edge_deg!r}"
            )

    @classmethod
    def of(cls, params: TaskParams) -> FitLimits:
        """The limits of an env's physical action space: γ_max and Ψ_max."""
        return cls(math.degrees(params.max_attack), math.degrees(params.max_edge))


#: The default env's action limits.
ENV_LIMITS = FitLimits.of(DEFAULT_TASK)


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
        max_tilt_deg: atan(max hypot(T, μ_eff)) [°], the snow reaction's full tilt (T across
            the motion, μ_eff of Eq. 37 along it): what WedgeTurn-v2's lean limit bounds.
        min_mu_eff: smallest μ_eff (Eq. 37) in the turn: v2's cutting floor bounds it.
        min_leg_margin_deg: smallest Ψ^(l) + Ψ^(r) − (γ^(r) − γ^(l)) [°] in the turn: the
            paper's leg geometry (Section 3, Fig. 4; Eq. 29 with κ ≥ 1) holds where ≥ 0.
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
    max_tilt_deg: float
    min_mu_eff: float
    min_leg_margin_deg: float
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


class TurnStats(NamedTuple):
    """One turn from V_start = 1 m/s; every length and time scales as in the docstring
    (:func:`scaled_fit` scales them to V*)."""

    drift: float
    dx: float
    r_min: float
    max_lean_deg: float
    max_lateral_g: float
    v_mean: float
    turn_time: float
    max_tilt_deg: float
    min_mu_eff: float
    min_leg_margin_deg: float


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
) -> TurnStats:
    """Drift, Δx, R_min (Eq. 39), lean atan(max|T|) (Eq. 12), max |F| (Eq. 20), mean speed,
    duration, full tilt atan(max hypot(T, μ_eff)), min μ_eff (Eq. 37) and the leg-geometry
    margin of one turn from 1 m/s; NaN where the turn cannot be solved."""
    try:
        sol = solve_reference(
            _setup(alpha_deg, beta_m_deg, gamma_w_deg, kappa, a0), 1, STATS_SAMPLES
        )
    except (ValueError, TurnFailedError):
        return TurnStats(*([math.nan] * len(TurnStats._fields)))
    controls = SkiControls(
        *(sol[c] for c in ("load_left", "gamma_left", "gamma_right", "psi_left", "psi_right"))
    )
    mu_eff, turn = force_coefficients(controls)
    c = controls
    margin = c.psi_left + c.psi_right - (c.gamma_right - c.gamma_left)  # ≥ 0: tips apart
    t, v = sol["t"], sol["v"]
    duration = float(t[-1] - t[0])
    return TurnStats(
        drift=float(v[-1] / v[0] - 1.0),
        dx=float(sol["x"][-1] - sol["x"][0]),
        r_min=float(np.min(sol["r"])),
        max_lean_deg=math.degrees(math.atan(float(np.max(np.abs(turn))))),
        max_lateral_g=float(np.max(np.abs(F(math.radians(alpha_deg), sol["beta"], turn)))),
        v_mean=float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)) / duration),
        turn_time=duration,
        max_tilt_deg=math.degrees(math.atan(float(np.max(np.hypot(turn, mu_eff))))),
        min_mu_eff=float(np.min(mu_eff)),
        min_leg_margin_deg=math.degrees(float(np.min(margin))),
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
    unit_dx: float,
    max_wedge_deg: float,
    max_edge_deg: float,
) -> tuple[float, float, str, TurnStats]:
    """(γ_w [°], κ, status, stats at 1 m/s) for a turn of Δx = ``unit_dx`` at 1 m/s
    (L*/V*², the scaling of the module docstring); status "ok", "wedge", "decay", "edge",
    "speed" or "none" (see :func:`fit_textbook`)."""
    curve = _curve(alpha_deg, beta_m_deg, a0, max_edge_deg)
    limits = (max_wedge_deg, max_edge_deg / max_wedge_deg)
    g_top, top = max_wedge_deg, curve.point(max_wedge_deg)
    if top == DECAY:  # the curve ends below the wedge limit
        g_top = curve.bound(DECAY, max_wedge_deg)
        top = EDGE if g_top is None else curve.point(g_top)
    if top == EDGE:
        g, k, status = *limits, "speed"
    elif top[1] < unit_dx:
        g, k, status = g_top, top[0], "wedge" if g_top == max_wedge_deg else "decay"
    else:
        g_edge = curve.bound(EDGE, g_top)
        g_bottom = g_top / 4096 if g_edge is None else g_edge  # None: Ψ_m never binds
        bottom = curve.point(g_bottom)
        if isinstance(bottom, str):
            g, k, status = *limits, "none"
        elif bottom[1] > unit_dx:
            g, k, status = g_bottom, bottom[0], "edge"
        else:

            def excess(gamma_w_deg: float) -> float:  # Δx grows with γ_w
                p = curve.point(gamma_w_deg)
                return p[1] - unit_dx if not isinstance(p, str) else (-1.0 if p == EDGE else 1.0)

            # The tightest bracket among the known points of [γ_bottom, γ_top].
            known = [
                (g, p[1])
                for g, p in curve.points.items()
                if not isinstance(p, str) and g_bottom <= g <= g_top
            ]
            lo = max(g for g, dx in known if dx <= unit_dx)
            hi = min(g for g, dx in known if dx >= unit_dx and g >= lo)
            g = lo if lo == hi else brentq(excess, lo, hi, xtol=WEDGE_XTOL_DEG)
            p = curve.point(g)
            g, k, status = (g, p[0], "ok") if not isinstance(p, str) else (*limits, "none")
    return g, k, status, _turn_stats(alpha_deg, beta_m_deg, g, k, a0)


def zero_drift_kappa(
    slope_deg: float,
    gamma_w_deg: float,
    beta_m_deg: float = PAPER.beta_m_deg,
    a0: float = PAPER.a0,
    max_edge_deg: float = ENV_LIMITS.max_edge_deg,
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


def fit_textbook(target: FitTarget, limits: FitLimits = ENV_LIMITS) -> TextbookFit:
    """γ_w and κ for zero speed drift and Δx = L* per turn (module docstring).

    Never raises for an unreachable target: the result then has ``ok=False``, a
    ``reason`` naming the limit and the nearest feasible parameters.  Cached on
    (α, β_m, A_0, L*/V*², limits).
    """
    v2 = target.target_speed * target.target_speed
    g, k, status, stats = _fit_unit(
        round(float(target.slope_deg), 9),
        round(float(target.beta_m_deg), 9),
        round(float(target.a0), 12),
        round(target.turn_length / v2, 12),
        round(float(limits.max_wedge_deg), 9),
        round(float(limits.max_edge_deg), 9),
    )
    if status == "speed" and not math.isfinite(stats.drift):
        status = "none"
    reason = _reason(status, target, limits, g, stats.dx * v2, stats.drift)
    return scaled_fit(target, g, k, stats, status == "ok", reason)


def _reason(
    status: str, target: FitTarget, limits: FitLimits, g: float, dx: float, drift: float
) -> str:
    """The ``reason`` of a fit with this ``_fit_unit`` status (Δx = ``dx`` [m])."""
    max_wedge, max_edge = limits.max_wedge_deg, limits.max_edge_deg
    turn = (
        f"a {target.turn_length:g} m turn at {target.target_speed:g} m/s on {target.slope_deg:g}°"
    )
    both = f"gamma_w = max_wedge = {max_wedge:g}° and kappa*gamma_w = max_edge = "
    both += f"{max_edge:g}°; using both limits"
    reasons = {
        "ok": "fitted",
        "wedge": f"wedge limit: {turn} needs gamma_w > max_wedge = {max_wedge:g}°; "
        f"using gamma_w = {g:g}° with its zero-drift kappa (dx = {dx:.3f} m)",
        "decay": f"A_m limit (Eq. 31): {turn} needs gamma_w > {g:.3f}°, where the speed "
        f"decays even at A_m = 0; using the longest zero-drift turn (dx = {dx:.3f} m)",
        "edge": f"edge limit: {turn} needs kappa*gamma_w > max_edge = {max_edge:g}°; "
        f"using the shortest zero-drift turn within it (gamma_w = {g:.3f}°, dx = {dx:.3f} m)",
        "speed": f"edge limit: the speed grows ({drift:+.2%} per turn) even at {both}",
        "none": f"no zero-drift turn: the reference turn cannot be solved at {both}",
    }
    return reasons[status]


def scaled_fit(
    target: FitTarget, g: float, k: float, stats: TurnStats, ok: bool, reason: str
) -> TextbookFit:
    """The fit at V*: the unit-speed turn's lengths scaled by V*², times by V* (Eqs. 15–17)."""
    v = target.target_speed
    v2 = v * v
    return TextbookFit(
        slope_deg=float(target.slope_deg),
        target_speed=float(v),
        turn_length=float(target.turn_length),
        beta_m_deg=float(target.beta_m_deg),
        a0=float(target.a0),
        gamma_w_deg=g,
        kappa=k,
        drift_per_turn=stats.drift,
        dx_per_turn=stats.dx * v2,
        r_min=stats.r_min * v2,
        max_lean_deg=stats.max_lean_deg,
        max_lateral_g=stats.max_lateral_g,
        v_mean=stats.v_mean * v,
        turn_time=stats.turn_time * v,
        max_tilt_deg=stats.max_tilt_deg,
        min_mu_eff=stats.min_mu_eff,
        min_leg_margin_deg=stats.min_leg_margin_deg,
        ok=ok,
        reason=reason,
    )


__all__ = [
    "DEFAULT_TASK",
    "ENV_LIMITS",
    "FitLimits",
    "FitTarget",
    "TextbookFit",
    "TurnStats",
    "fit_textbook",
    "scaled_fit",
    "zero_drift_kappa",
]
