"""The fitted textbook as a policy: the paper's control functions (Eqs. 22–34) with
(γ_w, κ) from :func:`wedge_env.fit.fit_textbook` per episode, and a speed trim of κ.

The fit (:mod:`wedge_env.fit`) makes one reference turn that starts at V* end at V* and
advance Δx = L*.  At the paper's β* and A_0 it is read from the shipped table
(:mod:`wedge_env.fit_table`, interpolated: a new task costs no root finding) where that
answers, and solved otherwise (another β* or A_0, off the table, at an action limit).
Where no fit exists within the action limits, the policy uses the nearest feasible
parameters the fit returns, with its speed trim.

## Zero drift is neutral: the speed trim

Because V_end/V_start does not depend on V_start (Eq. 15 is linear in V), a zero-drift
turn keeps whatever speed it starts with: a run that reaches the turn boundary slower
than V* stays slower, and its turns shorter by (V/V*)² (Eq. 17).  In WedgeTurn-v1 the
first, partial turn from a random β0 and the symmetric-wedge stance at reset (with v1's
rate limits) cost some speed, so an untrimmed policy runs below V* with short turns.

:class:`FittedTextbookPolicy` therefore trims the edging.  The fit's own reference turn
gives the speed profile u(s) = V(β)/V_start over s = d β/β_m ∈ [−0.9999, 0.9999] (d the
turn direction; :meth:`wedge_env.fit.TextbookFit.speed_profile`, tabulated once per fit
and read with ``np.interp``).  It is scale-free, since Eq. 15 is linear in V: a turn on
the fitted controls that starts at V* runs at V* u(s).  From the observation alone (V,
V* = V − speed_error, β, d) each step has the speed error against that profile,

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
S = −∂ln(V_end/V_start)/∂ln κ, the drift's sensitivity to κ.  κ_eff is clipped to
[max(κ (1 − MAX_TRIM), κ at A_m = 0), min(κ (1 + MAX_TRIM), max_edge/γ_w)], so Ψ_m stays
inside the action space and ControlParams' limit, and the load share inside [0, 1].
``speed_gain=0`` switches the trim off (exactly the untrimmed controls).

The default gain, :data:`SPEED_GAIN`, was tuned on WedgeTurn-v1's defaults; what it
achieves (Δx per turn, speed, valid steps, return) is measured in results/audit/comparison.md
(``python -m wedge_env.training.evaluate --policies all ...``, results/README.md).  The
env samples a turn's end (``turn_dx``, and the speed then) on the step where β reverses
or reaches 0.9999 β*, so a change of the peak by a thousandth of a degree moves it by one
step: single turns show a ±1-step jitter that the trim does not see and that is no drift.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from wedge_env.agents.textbook import TextbookPolicy, as_batch, env_task_params
from wedge_env.fit import FitLimits, FitTarget, TextbookFit, fit_textbook
from wedge_env.fit_table import fitted
from wedge_env.params import PAPER, ControlParams, a_m
from wedge_env.physics import SkiControls
from wedge_env.task import TaskParams, obs_entry, physical_obs

#: Decimals of the policy's cache keys: the observation is float32 (≈ 1e-7 relative).
KEY_DECIMALS = 3
#: Default gain of the policy's speed trim, κ_eff = κ (1 + gain e) (module docstring),
#: tuned on WedgeTurn-v1's defaults.
SPEED_GAIN = 4.0
#: The trim moves κ by at most this fraction of the fitted κ either way.
MAX_TRIM = 0.5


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
    solves the fit (root finding on the reference solver) and its speed profile; later
    calls hit the cache (a batch of N rows with the trim on costs N single-row
    evaluations, since each row has its own κ).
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
        table: read fits from the shipped table where it answers (False: always solve).
    """

    def __init__(
        self,
        params: TaskParams,
        a0: float = PAPER.a0,
        transition: str = "lookahead",
        turn_length: float | None = None,
        speed_gain: float = SPEED_GAIN,
        table: bool = True,
    ) -> None:
        params = env_task_params(params)  # an env or its TaskParams
        if params.action_mode != "physical":
            raise ValueError(
                "FittedTextbookPolicy needs action_mode='physical': in 'paper' mode the env "
                "fixes the wedge and leg angles that this policy fits"
            )
        if not (math.isfinite(speed_gain) and speed_gain >= 0.0):
            raise ValueError(f"speed_gain must be a finite number >= 0, got {speed_gain!r}")
        self.limits = FitLimits.of(params)
        # Placeholder controls inside the limits (the paper's, where they fit); every
        # group gets its fitted ones.
        wedge = min(PAPER.gamma_w_deg, self.limits.max_wedge_deg)
        kappa = min(PAPER.kappa, self.limits.max_edge_deg / wedge)
        super().__init__(params, None, wedge, a0, kappa, transition)
        names = self.obs_names
        if turn_length is None:
            if "target_turn_length" not in names:
                raise ValueError(
                    "the observation has no 'target_turn_length' entry (a WedgeTurn-v0 env?): "
                    "pass turn_length"
                )
        self.turn_length = turn_length
        self.speed_gain = float(speed_gain)
        self.table = bool(table)
        self._fitted: dict[tuple[float, ...], ControlParams] = {}
        self._trims: dict[tuple[float, ControlParams], _Trim] = {}

    def fit(self, slope: float, amplitude: float, speed: float, length: float) -> TextbookFit:
        """The fit for one observation's (α [rad], β* [rad], V* [m/s], L* [m]): from the
        shipped table (:mod:`wedge_env.fit_table`) where it answers, else solved."""
        target = FitTarget(
            round(max(math.degrees(slope), 0.1), KEY_DECIMALS),
            round(max(speed, 0.1), KEY_DECIMALS),
            round(max(length, 0.1), KEY_DECIMALS),
            round(min(max(math.degrees(amplitude), 0.1), 89.9), KEY_DECIMALS),
            self.control.a0,
        )
        return fitted(target, self.limits) if self.table else fit_textbook(target, self.limits)

    def trimmed_kappa(self, obs: np.ndarray) -> np.ndarray:
        """κ_eff of each row of ``obs`` (N, n, as the env gives it): κ_fit (1 + gain e), e the
        speed error against the fitted turn's profile, clipped to the module docstring's
        bounds."""
        obs, _ = as_batch(obs, len(self.obs_names))
        obs = physical_obs(obs, self.params)  # v2 observes scaled entries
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


__all__ = ["KEY_DECIMALS", "MAX_TRIM", "SPEED_GAIN", "FittedTextbookPolicy"]
