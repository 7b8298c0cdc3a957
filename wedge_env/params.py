"""Frozen, validated parameter sets of the wedge-turn model.

SI units and radians inside; ``from_deg`` constructors and ``*_deg`` properties are the
user boundary.  Every dataclass validates itself in ``__post_init__`` (which also runs on
``dataclasses.replace``), and a bad value raises a ``ValueError`` naming the field and its
allowed range.  Derived quantities (Ψ_m of Eq. 29, A_m of Eq. 31) are properties, so they
can never go stale.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

#: Gravitational acceleration [m/s²].
GRAVITY = 9.81

#: The paper starts and ends each β-integration at ±0.9999 β_m, because F(±β_m) = 0
#: (Eq. 21) makes Eqs. 15–18 singular there (Section 3).
TURN_END_FRACTION = 0.9999


def check_range(
    name: str,
    value: float,
    lo: float | None,
    hi: float | None,
    *,
    lo_open: bool = True,
    hi_open: bool = False,
    unit: str = "",
    scale: float = 1.0,
    allow_inf: bool = False,
) -> None:
    """Raise ValueError naming ``name`` unless ``value`` lies in the interval.

    ``scale`` converts the value for the message (radians shown in degrees); ``allow_inf``
    admits +inf (a limit that is switched off).
    """
    # numbers.Real admits NumPy scalars (np.float32 is no float subclass); bool is refused.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an int beyond float range
        finite = False
    if not finite:
        if allow_inf and value == math.inf:
            return
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    shown = value / scale
    ok = True
    if lo is not None:
        ok &= value > lo if lo_open else value >= lo
    if hi is not None:
        ok &= value < hi if hi_open else value <= hi
    if not ok:
        interval = interval_text(lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit, scale=scale)
        raise ValueError(f"{name} must be in {interval}, got {shown:g}{unit}")


def interval_text(
    lo: float | str | None,
    hi: float | str | None,
    *,
    lo_open: bool = True,
    hi_open: bool = False,
    unit: str = "",
    scale: float = 1.0,
) -> str:
    """An interval as the range messages and the env's manual write it, in the user's unit
    (``scale``: SI per user unit), e.g. ``(0°, 45°]``; a str bound is another setting's name."""

    def bound(b: float | str | None, missing: str) -> str:
        if isinstance(b, str):
            return b
        return missing if b is None else f"{b / scale:g}{unit}"

    left, right = bound(lo, "-inf"), bound(hi, "inf")
    return f"{'(' if lo_open else '['}{left}, {right}{')' if hi_open else ']'}"


#: One degree in radians.
DEG = math.pi / 180.0


@dataclass(frozen=True)
class PaperNumbers:
    """The paper's reference set-up (Section 3), in the paper's own units.

    This is the one place these numbers are written: the parameter defaults, the textbook
    policies, the paper reproduction and the fidelity check all read :data:`PAPER`.
    """

    #: Slope inclination α [deg].
    slope_deg: float = 7.0
    #: Turn amplitude β_m [deg].
    beta_m_deg: float = 40.0
    #: Wedge angle γ_w [deg] (Eq. 22).
    gamma_w_deg: float = 20.0
    #: Edging factor κ, Ψ_m = κ γ_w (Eq. 29).
    kappa: float = 1.67
    #: Outside-ski load at the fall line A_0 (Eq. 32).
    a0: float = 0.8
    #: Initial speed V_0 [m/s].
    v0: float = 3.0


#: The paper's set-up (Section 3): α = 7°, β_m = 40°, γ_w = 20°, κ = 1.67, A0 = 0.8, V0 = 3 m/s.
PAPER = PaperNumbers()


@dataclass(frozen=True)
class Slope:
    """A plane ski slope of inclination ``alpha`` [rad], α ∈ (0°, 45°]."""

    alpha: float

    def __post_init__(self) -> None:
        check_range("slope alpha", self.alpha, 0.0, 45 * DEG, unit="°", scale=DEG)

    @classmethod
    def from_deg(cls, alpha_deg: float) -> Slope:
        return cls(alpha=math.radians(alpha_deg))

    @property
    def alpha_deg(self) -> float:
        return math.degrees(self.alpha)


@dataclass(frozen=True)
class ControlParams:
    """Parameters of the paper's control functions (Section 2.2).

    Attributes:
        beta_m: turn amplitude β_m [rad], the extreme traverse angle, in (0°, 90°).
        gamma_w: wedge angle γ_w = γ^(r) − γ^(l) [rad] (Eq. 22), in (0°, 90°).
        kappa: edging factor κ of Eq. 29, Ψ_m = κ γ_w, κ > 0 (and Ψ_m ≤ 80°).
        a0: load of the outside ski at the fall line A_0 (Eq. 32), in [0, 1].
    """

    beta_m: float
    gamma_w: float
    kappa: float
    a0: float

    def __post_init__(self) -> None:
        check_range("beta_m", self.beta_m, 0.0, 90 * DEG, hi_open=True, unit="°", scale=DEG)
        check_range("gamma_w", self.gamma_w, 0.0, 90 * DEG, hi_open=True, unit="°", scale=DEG)
        check_range("kappa", self.kappa, 0.0, None)
        check_range("a0", self.a0, 0.0, 1.0, lo_open=False)
        # tan Ψ must stay finite and positive on the outside ski (Eqs. 3, 29): Ψ_m ≤ 80°,
        # the env's largest edge angle too.
        check_range("psi_m = kappa*gamma_w", self.psi_m, 0.0, 80 * DEG, unit="°", scale=DEG)

    @classmethod
    def from_deg(
        cls,
        beta_m_deg: float = PAPER.beta_m_deg,
        gamma_w_deg: float = PAPER.gamma_w_deg,
        kappa: float = PAPER.kappa,
        a0: float = PAPER.a0,
    ) -> ControlParams:
        """The paper's reference set-up by default (Section 3)."""
        return cls(math.radians(beta_m_deg), math.radians(gamma_w_deg), kappa, a0)

    @property
    def psi_m(self) -> float:
        """Leg angle Ψ_m = κ γ_w [rad] (Eq. 29)."""
        return self.kappa * self.gamma_w

    @property
    def beta_m_deg(self) -> float:
        return math.degrees(self.beta_m)

    @property
    def gamma_w_deg(self) -> float:
        return math.degrees(self.gamma_w)

    @property
    def psi_m_deg(self) -> float:
        return math.degrees(self.psi_m)


@dataclass(frozen=True)
class InitialState:
    """Initial state of a run: speed ``v0`` [m/s] > 0, traverse angle ``beta0`` [rad] in
    (−90°, 90°), and position ``x0``, ``y0`` [m]."""

    v0: float
    beta0: float = 0.0
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        check_range("v0", self.v0, 0.0, None, unit=" m/s")
        check_range("beta0", self.beta0, -90 * DEG, 90 * DEG, hi_open=True, unit="°", scale=DEG)
        check_range("x0", self.x0, None, None)
        check_range("y0", self.y0, None, None)


def balanced_load(tan_alpha: Any, sin_beta: Any, gamma_w: float, psi_m: float) -> Any:
    """Load A_N^(l) of the left ski that makes F = 0 (Eq. 20) at traverse angle β in the
    symmetric transition wedge (A_γ = A_Ψ = 1/2, Eqs. 22–28): (1 − 2A) cos(γ_w/2)
    tan(Ψ_m/2) = tan α sin β.  At β = +β_m this is A_m of Eq. 31.  Floats or arrays."""
    return 0.5 * (1.0 - tan_alpha * sin_beta / (math.cos(gamma_w / 2.0) * math.tan(psi_m / 2.0)))


def a_m(alpha: float, control: ControlParams) -> float:
    """Load of the left ski at β = +β_m that makes F(±β_m) = 0 (Eq. 31)."""
    return balanced_load(math.tan(alpha), math.sin(control.beta_m), control.gamma_w, control.psi_m)


@dataclass(frozen=True)
class PaperSetup:
    """A complete set-up of the paper's model: slope, control functions and initial state.

    Refuses parameter sets whose A_m (Eq. 31) lies outside [0, 1], because the transition
    condition of Eq. 30 can then not be met with a load share in [0, 1].
    """

    slope: Slope = field(default_factory=lambda: Slope.from_deg(PAPER.slope_deg))
    control: ControlParams = field(default_factory=ControlParams.from_deg)
    initial: InitialState = field(
        default_factory=lambda: InitialState(
            v0=PAPER.v0, beta0=-TURN_END_FRACTION * math.radians(PAPER.beta_m_deg)
        )
    )

    def __post_init__(self) -> None:
        am = self.a_m
        if not 0.0 <= am <= 1.0:
            raise ValueError(
                f"A_m (Eq. 31) = {am:.4g} lies outside [0, 1] for slope "
                f"{self.slope.alpha_deg:g}°, beta_m {self.control.beta_m_deg:g}°, "
                f"gamma_w {self.control.gamma_w_deg:g}°, kappa {self.control.kappa:g}: "
                "the transition condition of Eq. 30 cannot be met; use a gentler slope, "
                "a smaller beta_m or a larger wedge/edge angle"
            )

    @classmethod
    def paper(
        cls,
        slope_deg: float = PAPER.slope_deg,
        beta_m_deg: float = PAPER.beta_m_deg,
        gamma_w_deg: float = PAPER.gamma_w_deg,
        kappa: float = PAPER.kappa,
        a0: float = PAPER.a0,
        v0: float = PAPER.v0,
    ) -> PaperSetup:
        """The paper's set-up (Section 3); the run starts at β = −0.9999 β_m, x = y = 0."""
        control = ControlParams.from_deg(beta_m_deg, gamma_w_deg, kappa, a0)
        return cls(
            slope=Slope.from_deg(slope_deg),
            control=control,
            initial=InitialState(v0=v0, beta0=-TURN_END_FRACTION * control.beta_m),
        )

    @property
    def a_m(self) -> float:
        """A_m of Eq. 31."""
        return a_m(self.slope.alpha, self.control)
