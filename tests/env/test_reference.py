"""The β-reference solver (Eqs. 15-18): agreement with time-stepped RK4, symmetry, failures."""

from __future__ import annotations

import dataclasses
import itertools
import math
import time

import numpy as np
import pytest

from wedge_env.control_functions import control_functions
from wedge_env.params import TURN_END_FRACTION, InitialState, PaperSetup
from wedge_env.physics import State, force_coefficients, rhs
from wedge_env.reference import COLUMNS, ReferenceSolution, TurnFailedError, solve_reference

N_TURNS = 6


def _derivative(state: State, direction: int, setup: PaperSetup) -> State:
    """Eqs. 10-14 with the controls of Eqs. 22-34 evaluated at this very state."""
    alpha = setup.slope.alpha
    controls = control_functions(state.beta, direction, setup.control, alpha)
    return rhs(state, alpha, *force_coefficients(controls))


def _continuous_rk4_step(state: State, direction: int, setup: PaperSetup, h: float) -> State:
    """One classical RK4 step that re-evaluates the controls in every stage.

    physics.rk4 holds the controls over a step (an env action); this oracle does not, so
    that it converges to the β-reference at 4th order.
    """
    u = np.array(state)

    def f(w: np.ndarray) -> np.ndarray:
        return np.array(_derivative(State(*w), direction, setup))

    k1 = f(u)
    k2 = f(u + 0.5 * h * k1)
    k3 = f(u + 0.5 * h * k2)
    k4 = f(u + h * k3)
    return State(*(u + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)))


def _time_stepped_run(
    setup: PaperSetup, n_turns: int, dt: float, query_times: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-step RK4 in t that switches the turn direction when β reaches ±0.9999 β_m.

    The step that crosses the transition is shortened by bisection so that it lands on it,
    as the reference does.  Returns the turn ends (t, V, β, x, y) and the states at
    ``query_times`` (sorted), each from a partial step off the last grid point.
    """
    b_end = TURN_END_FRACTION * setup.control.beta_m
    init = setup.initial
    state = State(init.v0, init.beta0, init.x0, init.y0)
    direction = 1 if init.beta0 <= 0.0 else -1
    t, q = 0.0, 0
    ends: list[tuple[float, ...]] = []
    queried = np.full((len(query_times), 4), np.nan)
    while len(ends) < n_turns:
        h = dt
        new = _continuous_rk4_step(state, direction, setup, h)
        crossed = direction * new.beta >= b_end
        if crossed:
            lo, hi = 0.0, h
            for _ in range(55):  # dt / 2^55 is below the rounding of t
                mid = 0.5 * (lo + hi)
                if direction * _continuous_rk4_step(state, direction, setup, mid).beta >= b_end:
                    hi = mid
                else:
                    lo = mid
            h = hi
            new = _continuous_rk4_step(state, direction, setup, h)
        while q < len(query_times) and query_times[q] <= t + h:
            queried[q] = _continuous_rk4_step(state, direction, setup, query_times[q] - t)
            q += 1
        t += h
        state = new
        if crossed:
            ends.append((t, *state))
            direction = -direction
    return np.array(ends), queried


@pytest.fixture(scope="module")
def paper_reference() -> ReferenceSolution:
    return solve_reference(PaperSetup.paper(), N_TURNS)


def _rk4_errors(ref: ReferenceSolution, dt: float) -> dict[str, float]:
    """Largest |RK4 − reference| at the reference's sample times and at the turn ends."""
    turn = ref["turn"]
    interior = np.ones(len(ref), dtype=bool)
    for k in range(N_TURNS):
        idx = np.flatnonzero(turn == k)
        interior[[idx[0], idx[-1]]] = False  # turn ends are compared separately
    ends, queried = _time_stepped_run(ref.setup, N_TURNS, dt, ref["t"][interior])
    last = np.array([np.flatnonzero(turn == k)[-1] for k in range(N_TURNS)])
    errors = {
        name: float(np.max(np.abs(queried[:, i] - ref[name][interior])))
        for i, name in enumerate(("v", "beta", "x", "y"))
    }
    for i, name in enumerate(("t", "v", "beta", "x", "y")):
        errors[f"{name}_end"] = float(np.max(np.abs(ends[:, i] - ref[name][last])))
    return errors


def test_time_stepped_rk4_agrees_with_the_reference(paper_reference: ReferenceSolution) -> None:
    """Measured at dt = 1 ms over 6 turns (10.1 s): |ΔV| 1.2e-7 m/s, |Δβ| 2.1e-7 rad,
    |Δx| 2.0e-7 m, |Δy| 3.3e-7 m at the reference's samples; at the turn ends |Δt| 1.6e-7 s,
    |ΔV| 4.0e-8 m/s, |Δx| 5.9e-7 m, |Δy| 3.2e-9 m.  dt = 2 ms gives 15-16× larger errors
    (4th order).  The bounds are about twice the measurements."""
    coarse = _rk4_errors(paper_reference, 2e-3)
    fine = _rk4_errors(paper_reference, 1e-3)
    assert fine["v"] < 3e-7 and fine["v_end"] < 1e-7
    assert fine["beta"] < 5e-7
    assert fine["x"] < 5e-7 and fine["x_end"] < 1.2e-6
    assert fine["y"] < 7e-7 and fine["y_end"] < 1e-8
    assert fine["t_end"] < 4e-7
    for name in ("v", "beta", "x", "y", "t_end", "x_end"):
        assert coarse[name] / fine[name] > 12.0, (name, coarse[name], fine[name])


def test_reference_columns_and_records(paper_reference: ReferenceSolution) -> None:
    ref = paper_reference
    assert set(ref.data) == set(COLUMNS)
    assert all(np.all(np.isfinite(ref[c])) for c in COLUMNS if c != "r")
    assert np.all(ref["r"] > 0.0)
    assert np.array_equal(np.unique(ref["turn"]), np.arange(N_TURNS))
    b_end = TURN_END_FRACTION * ref.setup.control.beta_m
    for k in range(N_TURNS):
        beta = ref["beta"][ref["turn"] == k]
        direction = 1 if k % 2 == 0 else -1  # the run starts at −0.9999 β_m: a left turn
        assert beta[0] == pytest.approx(-direction * b_end)
        assert beta[-1] == pytest.approx(direction * b_end)
        assert np.all(direction * np.diff(beta) > 0.0)
    assert np.all(np.diff(ref["t"]) >= 0.0) and np.all(np.diff(ref["x"]) >= 0.0)
    records = ref.turn_records()
    assert [r["turn"] for r in records] == list(range(N_TURNS))
    assert records[-1]["t_end"] == ref["t"][-1]
    for r in records:
        assert r["v_min"] <= r["v_max"] and r["mu_eff_min"] <= r["mu_eff_max"]


def test_reference_is_mirror_symmetric(paper_reference: ReferenceSolution) -> None:
    """A run from +0.9999 β_m is the mirror image (β → −β, y → −y) of one from −0.9999 β_m."""
    setup = paper_reference.setup
    start = dataclasses.replace(setup.initial, beta0=-setup.initial.beta0)
    mirrored = solve_reference(dataclasses.replace(setup, initial=start), N_TURNS)
    for name in ("t", "x", "v", "mu_eff", "r", "turn"):
        np.testing.assert_allclose(mirrored[name], paper_reference[name], rtol=1e-12)
    for name in ("beta", "y"):
        np.testing.assert_allclose(mirrored[name], -paper_reference[name], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(mirrored["load_left"], 1.0 - paper_reference["load_left"])
    np.testing.assert_allclose(mirrored["gamma_left"], -paper_reference["gamma_right"])
    np.testing.assert_allclose(mirrored["psi_left"], paper_reference["psi_right"])


def test_stationary_traverse_raises() -> None:
    """A0 = 0, κ = 2.5: F changes sign at β ≈ −1.23° in the first turn."""
    with pytest.raises(TurnFailedError, match=r"turn 0 .*beta = -1\.2\d+°.*stationary") as info:
        solve_reference(PaperSetup.paper(a0=0.0, kappa=2.5), N_TURNS)
    assert info.value.turn == 0
    assert math.degrees(info.value.beta) == pytest.approx(-1.23, abs=0.01)


def test_asymptotic_traverse_raises_instead_of_overflowing() -> None:
    """α = 12°, A0 = 0: F → 0 only linearly at β = 0, so t and V grow without bound."""
    with pytest.raises(TurnFailedError, match=r"turn 0 .*stationary traverse"):
        solve_reference(PaperSetup.paper(slope_deg=12.0, a0=0.0), N_TURNS)


def test_stopping_skier_raises() -> None:
    """α = 1°, κ = 3 brakes about 40 % of V per turn; from 5 cm/s the skier stops in turn 3."""
    setup = PaperSetup.paper(slope_deg=1.0, kappa=3.0, v0=0.05)
    with pytest.raises(TurnFailedError, match=r"turn 3 cannot finish at beta = .*speed falls"):
        solve_reference(setup, N_TURNS)


@pytest.mark.parametrize(
    ("slope", "a0", "kappa"), list(itertools.product([3.0, 7.0, 15.0], [0.0, 0.1, 0.5], [1.0, 2.5]))
)
def test_reference_never_returns_nan(slope: float, a0: float, kappa: float) -> None:
    try:
        setup = PaperSetup.paper(slope_deg=slope, a0=a0, kappa=kappa)
    except ValueError:
        return  # A_m outside [0, 1]: refused before solving
    try:
        ref = solve_reference(setup, N_TURNS)
    except TurnFailedError as err:
        assert math.isfinite(err.beta) and 0 <= err.turn < N_TURNS
        return
    assert all(np.all(~np.isnan(ref[c])) for c in COLUMNS)


def test_bad_arguments_raise() -> None:
    setup = PaperSetup.paper()
    with pytest.raises(ValueError, match="n_turns"):
        solve_reference(setup, 0)
    with pytest.raises(ValueError, match="samples_per_turn"):
        solve_reference(setup, 1, samples_per_turn=1)
    outside = dataclasses.replace(
        setup, initial=InitialState(v0=3.0, beta0=0.99999 * math.radians(40.0))
    )
    with pytest.raises(ValueError, match="beta0"):
        solve_reference(outside, 1)


def test_six_paper_turns_solve_fast() -> None:
    """Measured about 0.11 s on one core; the bound only catches a pathological slowdown."""
    start = time.perf_counter()
    solve_reference(PaperSetup.paper(), N_TURNS)
    assert time.perf_counter() - start < 5.0
