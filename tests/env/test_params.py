"""Validation of the parameter dataclasses: every bad value names its field."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wedge_env.params import PAPER, ControlParams, InitialState, PaperSetup, Slope, a_m

NAN = float("nan")


@pytest.mark.parametrize("alpha_deg", [0.0, -1.0, 45.001, 90.0, NAN, math.inf])
def test_slope_rejects_alpha_outside_0_45(alpha_deg: float) -> None:
    with pytest.raises(ValueError, match="slope alpha"):
        Slope.from_deg(alpha_deg)


@pytest.mark.parametrize("alpha_deg", [1e-6, 7.0, 45.0])
def test_slope_accepts_alpha_in_0_45(alpha_deg: float) -> None:
    assert Slope.from_deg(alpha_deg).alpha_deg == pytest.approx(alpha_deg)


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("beta_m", {"beta_m_deg": 0.0}),
        ("beta_m", {"beta_m_deg": -5.0}),
        ("beta_m", {"beta_m_deg": 90.0}),
        ("beta_m", {"beta_m_deg": NAN}),
        ("gamma_w", {"gamma_w_deg": 0.0}),
        ("gamma_w", {"gamma_w_deg": -1.0}),
        ("gamma_w", {"gamma_w_deg": NAN}),
        ("kappa", {"kappa": 0.0}),
        ("kappa", {"kappa": -1.0}),
        ("kappa", {"kappa": NAN}),
        ("a0", {"a0": -0.01}),
        ("a0", {"a0": 1.01}),
        ("a0", {"a0": NAN}),
    ],
)
def test_control_params_reject_bad_field(field: str, kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=rf"^{field} must be"):
        ControlParams.from_deg(**kwargs)


@pytest.mark.parametrize("a0", [0.0, 1.0])
def test_a0_bounds_are_closed(a0: float) -> None:
    assert ControlParams.from_deg(a0=a0).a0 == a0


def test_error_message_states_the_allowed_range() -> None:
    with pytest.raises(ValueError, match=r"beta_m must be in \(0°, 90°\), got 95°"):
        ControlParams.from_deg(beta_m_deg=95.0)
    with pytest.raises(ValueError, match=r"a0 must be in \[0, 1\], got 1.5"):
        ControlParams.from_deg(a0=1.5)


@pytest.mark.parametrize("v0", [0.0, -1.0, NAN, math.inf])
def test_initial_state_rejects_bad_v0(v0: float) -> None:
    with pytest.raises(ValueError, match=r"^v0"):
        InitialState(v0=v0)


@pytest.mark.parametrize("value", ["7", None, True])
def test_non_numbers_raise_value_error(value: object) -> None:
    with pytest.raises(ValueError, match="slope alpha must be a finite number"):
        Slope(alpha=value)  # type: ignore[arg-type]


def test_numpy_scalars_are_accepted() -> None:
    assert Slope(alpha=np.float32(0.1)).alpha == pytest.approx(0.1)


def test_psi_m_and_a_m_of_the_paper_setup() -> None:
    setup = PaperSetup.paper()
    assert setup.control.psi_m_deg == pytest.approx(PAPER.kappa * PAPER.gamma_w_deg)  # Eq. 29
    # Eq. 31 by hand: tan 7° = 0.12278, sin 40° = 0.64279, cos 10° = 0.98481, tan 16.7° = 0.30001
    assert setup.a_m == pytest.approx(0.5 * (1 - 0.12278 * 0.64279 / (0.98481 * 0.30001)), 1e-4)
    assert a_m(setup.slope.alpha, setup.control) == setup.a_m


def test_paper_setup_refuses_a_m_outside_0_1() -> None:
    with pytest.raises(ValueError, match=r"A_m \(Eq. 31\) = -.* outside \[0, 1\]"):
        PaperSetup.paper(slope_deg=30.0, beta_m_deg=80.0, gamma_w_deg=5.0, kappa=1.0)


def test_replace_validates_every_dataclass() -> None:
    with pytest.raises(ValueError, match="slope alpha"):
        dataclasses.replace(Slope.from_deg(7.0), alpha=-0.1)
    with pytest.raises(ValueError, match="kappa"):
        dataclasses.replace(ControlParams.from_deg(), kappa=0.0)
    with pytest.raises(ValueError, match="v0"):
        dataclasses.replace(InitialState(v0=3.0), v0=0.0)
    setup = PaperSetup.paper()
    with pytest.raises(ValueError, match="A_m"):
        dataclasses.replace(setup, slope=Slope.from_deg(40.0))
    # A derived quantity follows a replaced field instead of going stale.
    steeper = dataclasses.replace(setup, slope=Slope.from_deg(8.0))
    assert steeper.a_m < setup.a_m
