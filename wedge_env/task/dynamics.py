"""One control interval of the task: actions → held controls → balance → RK4 → validity →
turn tracking → end.

:func:`task_step` is a pure function of (state, action, params), shared by the scalar env
(:mod:`wedge_env.env`) and the batched env (:mod:`wedge_env.vector`); each formula is spelled
once for floats and ``(N,)`` arrays through the namespace
:func:`~wedge_env.physics.array_namespace` picks.  The physics comes from
:mod:`wedge_env.physics` only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wedge_env.params import DEG, GRAVITY, PAPER, TURN_END_FRACTION, balanced_load
from wedge_env.physics import (
    V_FLOOR,
    F,
    FloatMath,
    Scalar,
    SkiControls,
    SkiTerms,
    array_namespace,
    force_coefficients,
    rk4,
    ski_terms,
    slope_trig,
)
from wedge_env.task.config import TaskParams, draw_reset_values
from wedge_env.task.observe import obs_entry
from wedge_env.task.reward import progress_potential, reward, reward_v0
from wedge_env.task.state import (
    CompletedTurn,
    Episode,
    Physical,
    StepOutput,
    TaskState,
    TurnTracker,
    Validity,
    tree_map,
)

#: Termination reasons, by code (0 = not terminated).  Checked in this order.
TERMINATION_REASONS = ("", "stopped", "turned_uphill", "left_corridor", "too_fast")
STOPPED, TURNED_UPHILL, LEFT_CORRIDOR, TOO_FAST = 1, 2, 3, 4

#: A turn that reverses before |β| reaches this fraction of the target amplitude does not
#: count as a turn: small wiggles near the fall line must not collect turn rewards.
MIN_TURN_FRACTION = 0.5


# -- actions ---------------------------------------------------------------------------------
def numeric_array(value: Any) -> np.ndarray | None:
    """``value`` (an action or a batch of actions) as a real numeric array, or None where it
    is not one: strings, bools, complex values, or a masked array with masked entries (a
    masked array without any gives its data)."""
    if isinstance(value, np.ma.MaskedArray):
        if np.ma.getmaskarray(value).any():
            return None
        value = np.ma.getdata(value)
    try:
        a = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return a if a.dtype.kind in "iuf" else None


def action_to_controls(action: Any, params: TaskParams) -> SkiControls:
    """Map a clipped action in [−1, 1]^k to the commanded controls (env docstring).

    ``action`` is a length-k sequence of floats or a ``(k, N)`` array.
    """
    if params.action_mode == "physical":
        a0, a1, a2, a3, a4 = action[0], action[1], action[2], action[3], action[4]
        return SkiControls(
            load_left=0.5 * (a0 + 1.0),
            gamma_left=-0.5 * (a1 + 1.0) * params.max_attack,
            gamma_right=0.5 * (a2 + 1.0) * params.max_attack,
            psi_left=0.5 * (a3 + 1.0) * params.max_edge,
            psi_right=0.5 * (a4 + 1.0) * params.max_edge,
        )
    a0, a1, a2 = action[0], action[1], action[2]
    share_gamma = 0.5 * (a1 + 1.0)  # A_γ^(l) of Eq. 22
    share_psi = 0.5 * (a2 + 1.0)  # A_Ψ^(l) of Eq. 26
    return SkiControls(
        load_left=0.5 * (a0 + 1.0),
        gamma_left=-share_gamma * params.wedge,  # Eq. (22)
        gamma_right=(1.0 - share_gamma) * params.wedge,  # Eqs. (22, 23)
        psi_left=share_psi * params.leg_angle,  # Eq. (26)
        psi_right=(1.0 - share_psi) * params.leg_angle,  # Eqs. (26, 27)
    )


def controls_to_action(controls: SkiControls, params: TaskParams) -> np.ndarray:
    """Inverse of :func:`action_to_controls` (unclipped), shape (k,) or (k, N).

    In ``"paper"`` mode only the left ski's shares are used; the right ski is implied.
    JAX controls give a JAX array (of their dtype), anything else a float64 NumPy array.
    """
    if params.action_mode == "physical":
        parts = [
            2.0 * controls.load_left - 1.0,
            -2.0 * controls.gamma_left / params.max_attack - 1.0,
            2.0 * controls.gamma_right / params.max_attack - 1.0,
            2.0 * controls.psi_left / params.max_edge - 1.0,
            2.0 * controls.psi_right / params.max_edge - 1.0,
        ]
    else:
        parts = [
            2.0 * controls.load_left - 1.0,
            -2.0 * controls.gamma_left / params.wedge - 1.0,
            2.0 * controls.psi_left / params.leg_angle - 1.0,
        ]
    xp = array_namespace(*parts)
    if xp is np or xp is FloatMath:
        return np.array(parts, dtype=np.float64)
    return xp.stack(xp.broadcast_arrays(*parts))


def initial_controls(params: TaskParams, slope: Scalar, beta0: Scalar) -> SkiControls:
    """The stance at reset: a balanced traverse in the paper's transition wedge.

    The wedge is symmetric (Eqs. 22–28 with A_γ = A_Ψ = 1/2): in physical mode γ_w =
    min(γ_w, γ_max) and Ψ_m = min(κγ_w, Ψ_max) of the paper's set-up (:data:`PAPER`), in paper
    mode the env's own.  The load puts F = 0 (Eq. 20) at β0, so the skier starts in a
    steady traverse: T = (1 − 2A_N^(l)) cos(γ_w/2) tan(Ψ_m/2) = tan α sin β0, which at
    β0 = ±β_m is the transition load A_m of Eqs. 30–31 (clipped to [0, 1]).  The paper's
    textbook starts from exactly this stance, so the rate limits do not delay its start.
    """
    if params.action_mode == "paper":
        gamma_w, psi_m = params.wedge, params.leg_angle
    else:
        gamma_w = min(PAPER.gamma_w_deg * DEG, params.max_attack)
        psi_m = min(PAPER.kappa * gamma_w, params.max_edge)
    xp = array_namespace(slope, beta0)
    tan_a, sin_b = xp.tan(slope), xp.sin(beta0)
    load = xp.clip(balanced_load(tan_a, sin_b, gamma_w, psi_m), 0.0, 1.0)
    half = max(0.5 * gamma_w, params.min_attack)
    edge = 0.5 * psi_m
    if params.rules.balanced_reset and params.action_mode == "physical":
        # Where the load clips (all weight on one ski), that ski's T = cos γ tan Ψ must
        # still meet tan α |sin β0| (F = 0, Eq. 20): raise both edges to the Ψ that does,
        # within Ψ_max and the lean limit (the tilt is then atan tan Ψ = Ψ).  The clipped
        # load is then exactly the balanced one (0 or 1).
        cap = min(params.max_edge, params.max_lean)
        need = xp.arctan(xp.abs(tan_a * sin_b) / math.cos(half))
        edge = xp.maximum(edge, xp.minimum(need, cap))
    return SkiControls(load, -half, half, edge, edge)


def hold_controls(
    commanded: SkiControls, held: SkiControls, params: TaskParams, xp: Any
) -> SkiControls:
    """The controls the skier can reach from ``held`` within one step.

    Each ski keeps at least ``min_attack`` of side-slip (γ^(l) ≤ −γ_min ≤ γ_min ≤ γ^(r),
    the wedge of Eq. 5), and each control moves towards its command by at most its rate
    limit times dt.  With v0's settings (no floor, infinite rates) it returns the command.
    """
    gl, gr = commanded.gamma_left, commanded.gamma_right
    if params.min_attack > 0.0:
        gl, gr = xp.minimum(gl, -params.min_attack), xp.maximum(gr, params.min_attack)
    load, pl, pr = commanded.load_left, commanded.psi_left, commanded.psi_right
    if params.max_load_rate != math.inf:
        step = params.max_load_rate * params.dt
        load = held.load_left + xp.clip(load - held.load_left, -step, step)
    if params.max_attack_rate != math.inf:
        step = params.max_attack_rate * params.dt
        gl = held.gamma_left + xp.clip(gl - held.gamma_left, -step, step)
        gr = held.gamma_right + xp.clip(gr - held.gamma_right, -step, step)
    if params.max_edge_rate != math.inf:
        step = params.max_edge_rate * params.dt
        pl = held.psi_left + xp.clip(pl - held.psi_left, -step, step)
        pr = held.psi_right + xp.clip(pr - held.psi_right, -step, step)
    return SkiControls(load, gl, gr, pl, pr)


def breaks_leg_geometry(controls: SkiControls, tol: float = 0.0) -> Scalar:
    """Whether ``controls`` cross the ski tips: an edge sum Ψ^(l) + Ψ^(r) (≈ the angle
    between straight legs, Section 3, Fig. 4) below the wedge γ^(r) − γ^(l) (Eq. 29 with
    κ < 1) by more than ``tol`` [rad].  Floats or arrays."""
    c = controls
    return c.gamma_right - c.gamma_left > c.psi_left + c.psi_right + tol


def geometry_violation_share(observations: Any, params: TaskParams) -> float:
    """The share of the observations (a rollout's, ``(T, n)`` or ``(T, N, n)``) whose held
    controls (entries 11–15) break the leg geometry (:func:`breaks_leg_geometry`): on v0/v1
    how often a policy asks for crossed tips, on v2 (which projects them) 0.  The float32
    observation rounds the angles, so ties (v2's projected stance) count within 1e-6 rad."""
    obs = np.asarray(observations, dtype=np.float64)
    held = SkiControls(
        *(
            obs_entry(obs, name, params)
            for name in ("load_left", "attack_left", "attack_right", "edge_left", "edge_right")
        )
    )
    return float(np.mean(breaks_leg_geometry(held, tol=1e-6)))


def leg_geometry(held: SkiControls, params: TaskParams, xp: Any) -> tuple[SkiControls, Scalar]:
    """(controls, broken): ``held`` (after the attack floor and the rate limits) kept to the
    paper's leg geometry, and whether it broke it.

    Section 3, Fig. 4: for straight legs the angle between them is Ψ_m ≈ Ψ^(l) + Ψ^(r),
    and Eq. 29 puts Ψ_m = κγ_w with κ ≳ 1: κ = 1 with the ski tips touching, more with
    them apart.  An edge sum below the wedge γ_w = γ^(r) − γ^(l) would cross the tips.
    Where a command asks for that, the tips touch and stop the wedge opening (and the
    edges flattening) further: both attacks shrink by the factor that puts the wedge at
    the edge sum, not below ``min_attack``; where the floor still leaves the wedge above
    the edge sum, both edges rise equally to meet it (at most Ψ_max; only a Ψ_max below
    ``min_attack`` could leave it broken).
    """
    gl, gr, pl, pr = held.gamma_left, held.gamma_right, held.psi_left, held.psi_right
    broken = breaks_leg_geometry(held)
    if xp is FloatMath:
        return (
            (SkiControls(held.load_left, *_project(gl, gr, pl, pr, True, params, xp)), True)
            if broken
            else (held, False)
        )
    if xp is not np:  # JAX: every skier through the `where`s
        return SkiControls(held.load_left, *_project(gl, gr, pl, pr, broken, params, xp)), broken
    # NumPy: most steps keep to it, and few skiers break it: project only those
    # (a value check, taken only for this namespace; the same arithmetic per skier).
    rows = np.flatnonzero(broken)
    if not rows.size:
        return held, broken
    out = [c.copy() for c in (gl, gr, pl, pr)]
    for c, value in zip(
        out, _project(gl[rows], gr[rows], pl[rows], pr[rows], True, params, xp), strict=True
    ):
        c[rows] = value
    return SkiControls(held.load_left, *out), broken


def _project(
    gl: Scalar, gr: Scalar, pl: Scalar, pr: Scalar, broken: Any, params: TaskParams, xp: Any
) -> tuple[Scalar, Scalar, Scalar, Scalar]:
    """(γ^(l), γ^(r), Ψ^(l), Ψ^(r)) projected onto the leg geometry where ``broken``."""
    edges = pl + pr
    shrink = xp.where(broken, edges / xp.maximum(gr - gl, 1e-300), 1.0)
    gl = xp.minimum(gl * shrink, -params.min_attack)
    gr = xp.maximum(gr * shrink, params.min_attack)
    raise_ = 0.5 * xp.maximum(gr - gl - edges, 0.0)
    psi_max = params.control_limits.psi_left
    return gl, gr, xp.minimum(pl + raise_, psi_max), xp.minimum(pr + raise_, psi_max)


# -- balance ------------------------------------------------------------------------------------
def full_tilt(turn_coef: Scalar, mu_eff: Scalar, xp: Any) -> Scalar:
    """tan of the snow reaction's tilt from the slope normal: its tangential part per unit
    normal load has T (Eq. 12) across the motion and μ_eff (Eq. 37) along it.  Spelled
    with sqrt, correctly rounded in every namespace (hypot is not: floats and NumPy
    would differ in the last bit)."""
    return xp.sqrt(turn_coef * turn_coef + mu_eff * mu_eff)


def balance(
    controls: SkiControls,
    beta: Scalar,
    slope: Scalar,
    alpha_trig: tuple[Scalar, Scalar],
    params: TaskParams,
    xp: Any,
) -> tuple[SkiControls, Scalar, Scalar, Scalar, SkiTerms]:
    """(applied controls, μ_eff, T, s, ski terms of the held controls): the controls the
    skier can balance.

    Where the held controls ask for more than the balance limit, both skis are released
    off their edges, tan Ψ^(i) → s·tan Ψ^(i); μ_eff (Eq. 37) and T (Eq. 12) are linear in
    tan Ψ, so they scale by s too.

    - v1, a lean limit: the snow reaction per unit weight is cos α (k̂ + Σ A_N tanΨ n̂_s)
      (Eqs. 3, 7), so its tilt from the slope normal across the direction of motion is
      atan|T|.  s puts |T| ≤ tan(max_lean).
    - v2, the same limit on the reaction's full tilt: its tangential part has T across
      the motion and μ_eff (Eq. 37) along it (the braking), so the tilt is
      atan hypot(T, μ_eff); s puts hypot(T, μ_eff) ≤ tan(max_lean).
    - v0, the lateral-acceleration limit: s puts |F| (Eq. 20) ≤ max_lateral_accel_g.
    """
    terms = ski_terms(controls, xp)
    mu_eff, turn_coef = force_coefficients(terms)  # Eqs. (37), (12): held over the step
    if params.rules.lean_limit:
        t_max = math.tan(params.max_lean)
        tilt = full_tilt(turn_coef, mu_eff, xp) if params.rules.full_tilt else xp.abs(turn_coef)
        scale = xp.minimum(1.0, t_max / xp.maximum(tilt, 1e-300))
    else:
        sin_a, cos_a = alpha_trig
        f_max = params.max_lateral_acceleration / GRAVITY
        f = F(slope, beta, turn_coef, alpha_trig)
        gravity = sin_a * xp.sin(beta)
        # With T = 0 only gravity turns the skier: releasing cannot change F.
        edged = turn_coef != 0.0
        want = (gravity + xp.copysign(f_max, f)) / xp.where(edged, cos_a * turn_coef, 1.0)
        scale = xp.where((xp.abs(f) > f_max) & edged, xp.clip(want, 0.0, 1.0), 1.0)
    # Most steps release nothing: floats and NumPy skip the release then (a value check,
    # taken only for these namespaces); under JAX the `where`s of _release do it.
    if (scale == 1.0) if xp is FloatMath else xp is np and not (scale < 1.0).any():
        return controls, mu_eff, turn_coef, scale, terms
    return _release(controls, scale, xp), scale * mu_eff, scale * turn_coef, scale, terms


def _release(controls: SkiControls, scale: Scalar, xp: Any) -> SkiControls:
    """``controls`` with both edges released where s < 1: tan Ψ → s·tan Ψ.  NumPy: few
    skiers release on a given step, so only their edges are recomputed."""

    def released(psi: Scalar, s: Scalar) -> Scalar:
        return xp.arctan(s * xp.tan(psi))

    edges = controls.psi_left, controls.psi_right
    if xp is np:
        rows = np.flatnonzero(scale < 1.0)
        out = [psi.copy() for psi in edges]
        for o, psi in zip(out, edges, strict=True):
            o[rows] = released(psi[rows], scale[rows])
    else:
        out = [xp.where(scale < 1.0, released(psi, scale), psi) for psi in edges]
    return controls._replace(psi_left=out[0], psi_right=out[1])


# -- validity -----------------------------------------------------------------------------------
def validity(phys: Physical, terms: SkiTerms, params: TaskParams, xp: Any) -> Validity:
    """Whether the snow-machining model holds for this step.

    The paper assumes that both skis move with the skier's velocity (Section 2.1).  A ski
    of length L_s yawing at ω = dβ/dt has a local side-slip V sin γ + ω s along it,
    s ∈ [−L_s/2, L_s/2]; where a = |ω| L_s/2 > V|sin γ| part of the ski slips the other
    way and cuts snow in the opposite direction.  That part is (1 − V|sin γ|/a)/2 of the
    ski; ``reversed_slip`` is its share weighted by each ski's cutting force A_N tan Ψ
    (``terms.cut_*``; the balance release scales both alike, so the share is the same
    for the held and the applied controls).  The step is valid where ``reversed_slip ≤
    max_reversed_slip`` and the turn radius R = V/|ω| (Eq. 39) is at least one ski length.
    """
    _, _, radius, reversed_slip, valid_radius = _path_measure(phys, terms, params, xp)
    valid_slip = reversed_slip <= params.max_reversed_slip
    valid = valid_radius & valid_slip
    return Validity(radius, reversed_slip, valid, reversed_slip, valid_radius, valid_slip, True)


def _path_measure(
    phys: Physical, terms: SkiTerms, params: TaskParams, xp: Any
) -> tuple[Scalar, Scalar, Scalar, Scalar, Scalar]:
    """(V ≥ 0, Σ cut, R, reversed_slip, R ≥ L_s) of :func:`validity` (ω = dβ/dt)."""
    rate = xp.abs(phys.beta_dot)
    a = rate * (0.5 * params.ski_length)
    v = xp.maximum(phys.v, 0.0)
    # cut·max(a − V|sin γ|, 0) = max(a·cut − V·brake, 0), brake = cut |sin γ| (Eq. 37)
    rev = xp.maximum(a * terms.cut_left - v * terms.brake_left, 0.0) + xp.maximum(
        a * terms.cut_right - v * terms.brake_right, 0.0
    )
    cut = terms.cut_left + terms.cut_right
    reversed_slip = rev / xp.maximum(2.0 * a * cut, 1e-300)
    radius = v / xp.maximum(rate, 1e-300)  # Eq. (39)
    return v, cut, radius, reversed_slip, radius >= params.ski_length


def ski_yaw_validity(
    phys: Physical,
    terms: SkiTerms,
    mu_eff: Scalar,
    yaw_left: Scalar,
    yaw_right: Scalar,
    params: TaskParams,
    xp: Any,
) -> Validity:
    """v2's validity: :func:`validity` with each ski's own yaw rate, and a cutting floor.

    Ski i points at β + γ^(i) (γ from the direction of motion, Eq. 5), so it yaws at
    ω_i = dβ/dt + dγ^(i)/dt (``yaw_*``: dγ/dt of the held attack over the step); its
    reversed part is (1 − V|sin γ^(i)|/a_i)/2 with a_i = |ω_i| L_s/2, weighted by its
    cutting force as before.  The paper assumes that the cutting force dominates the
    ski–snow Coulomb friction it neglects (Section 2.1), and puts small-attack turns
    approaching pure carving outside the model (Discussion: "the bending and twisting of
    skis may become crucial ... Coulomb's friction"): a step with μ_eff (Eq. 37, the
    cutting braking per unit weight) below ``min_cutting_mu`` (default 0.04, the order of gliding
    ski–snow friction coefficients) is invalid too.  The v1 measure stays in
    ``reversed_slip_path``.
    """
    v, cut, radius, path_slip, valid_radius = _path_measure(phys, terms, params, xp)
    half = 0.5 * params.ski_length
    a_l = xp.abs(phys.beta_dot + yaw_left) * half
    a_r = xp.abs(phys.beta_dot + yaw_right) * half
    rev = xp.maximum(a_l * terms.cut_left - v * terms.brake_left, 0.0) / xp.maximum(
        a_l, 1e-300
    ) + xp.maximum(a_r * terms.cut_right - v * terms.brake_right, 0.0) / xp.maximum(a_r, 1e-300)
    reversed_slip = rev / xp.maximum(2.0 * cut, 1e-300)
    valid_slip = reversed_slip <= params.max_reversed_slip
    valid_cutting = mu_eff >= params.min_cutting_mu
    valid = valid_radius & valid_slip & valid_cutting
    return Validity(
        radius, reversed_slip, valid, path_slip, valid_radius, valid_slip, valid_cutting
    )


_ALWAYS_VALID = Validity(math.inf, 0.0, True, 0.0, True, True, True)


# -- termination --------------------------------------------------------------------------------
def terminate(
    v_min: Scalar, abs_beta_max: Scalar, phys: Physical, params: TaskParams, xp: Any = None
) -> Scalar:
    """Termination code (0: running), detected at every RK4 stage (first match wins)."""
    xp = xp or array_namespace(phys.v)
    return xp.where(
        v_min < params.stop_speed,
        STOPPED,
        xp.where(
            abs_beta_max >= 0.5 * math.pi,
            TURNED_UPHILL,
            xp.where(
                xp.abs(phys.y) > params.corridor_half_width,
                LEFT_CORRIDOR,
                xp.where(phys.v > params.max_speed, TOO_FAST, 0),
            ),
        ),
    )


# -- reset and step -----------------------------------------------------------------------------
def initial_state(params: TaskParams, episode: Episode, v0: Scalar, beta0: Scalar) -> TaskState:
    """The state at reset.  The first turn goes away from the side β0 lies on."""
    xp = array_namespace(v0, beta0, *episode)
    if xp is np or xp is FloatMath:
        n = next((np.shape(v) for v in (v0, beta0, *episode) if np.ndim(v)), None)
        zero = 0.0 if n is None else np.zeros(n)
        arrays = np
    else:  # JAX: a batch of any shape, () for one skier under jax.vmap
        n = xp.broadcast_shapes(*(xp.shape(v) for v in (v0, beta0, *episode)))
        zero = xp.zeros(n, dtype=xp.result_type(v0, beta0, *episode))
        arrays = xp
    direction = xp.where(beta0 > 0.0, -1.0, 1.0) + zero
    amp = episode.target_amplitude
    full = xp.where(-direction * beta0 >= MIN_TURN_FRACTION * amp, 1.0, 0.0) + zero
    held = SkiControls(*(c + zero for c in initial_controls(params, episode.slope, beta0)))
    if params.rules.stance_action:
        prev = arrays.clip(controls_to_action(held, params), -1.0, 1.0)
    else:
        prev = arrays.zeros((params.action_dim, *(n or ())), dtype=arrays.result_type(zero))
    return TaskState(
        phys=Physical(zero, v0 + zero, beta0 + zero, zero, zero, zero),
        episode=Episode(*(e + zero for e in episode)),
        tracker=TurnTracker(
            direction=direction,
            t0=zero,
            x0=zero,
            y_min=zero,
            y_max=zero,
            distance=zero,
            extreme=direction * beta0 + zero,
            full=full,
            credit=zero,
            invalid_time=zero,
            prev_full=zero,
            prev_amplitude=zero,
            prev_duration=zero,
            prev_span=zero,
            prev_dx=zero,
            count=zero,
        ),
        controls=held,
        prev_action=tuple(prev.tolist()) if n is None else prev + zero,
    )


def task_step(
    state: TaskState,
    action: Any,
    params: TaskParams,
    alpha_trig: tuple[Scalar, Scalar] | None = None,
    beta_trig: tuple[Scalar, Scalar] | None = None,
) -> StepOutput:
    """Advance the task by one control interval with ``action`` (already clipped to [−1, 1]).

    ``action`` is a length-k float sequence (scalar state) or a ``(k, N)`` array.
    ``alpha_trig`` optionally passes :func:`~wedge_env.physics.slope_trig` of the episodes'
    slopes (constant within an episode: the batched env computes it at reset), and
    ``beta_trig`` (sin β, cos β) of the state's β (the last step's
    :attr:`~wedge_env.task.state.StepOutput.beta_trig`, so that no step computes them twice).
    """
    p, ep = state.phys, state.episode
    xp = array_namespace(p.v)
    dt = params.dt
    if alpha_trig is None:
        alpha_trig = slope_trig(ep.slope, xp)
    held = hold_controls(action_to_controls(action, params), state.controls, params, xp)
    rules = params.rules
    projected: Scalar = False
    if rules.leg_geometry:
        held, projected = leg_geometry(held, params, xp)
    applied, mu_eff, turn_coef, scale, terms = balance(
        held, p.beta, ep.slope, alpha_trig, params, xp
    )
    res = rk4(
        (p.v, p.beta, p.x, p.y),
        ep.slope,
        mu_eff,
        turn_coef,
        dt,
        params.n_substeps,
        alpha_trig=alpha_trig,
        xp=xp,
        beta_trig=beta_trig,
    )
    v, beta, x, y = res.state
    new_trig = xp.sin(beta), xp.cos(beta)
    # dβ/dt = g F / V (Eq. 12) at the new state under the controls just applied: what the
    # skier feels.  V is floored as in the RK4 stages; below stop_speed the episode ends.
    f = F(ep.slope, beta, turn_coef, alpha_trig, xp, sin_beta=new_trig[0])
    beta_dot = GRAVITY * f / xp.maximum(v, V_FLOOR)
    phys = Physical(p.t + dt, v, beta, x, y, beta_dot)
    reason = terminate(res.v_min, res.abs_beta_max, phys, params, xp)
    if rules.ski_yaw_validity:
        prev = state.controls
        yaw_l = (held.gamma_left - prev.gamma_left) / dt
        yaw_r = (held.gamma_right - prev.gamma_right) / dt
        val = ski_yaw_validity(phys, terms, mu_eff, yaw_l, yaw_r, params, xp)
    elif rules.validity:
        val = validity(phys, terms, params, xp)
    else:
        val = _ALWAYS_VALID
    tracker, completed, done = track_turn(state, phys, val.valid, reason, params, xp)
    prev_action = action.copy() if xp is np else tuple(action) if xp is FloatMath else action
    new = TaskState(phys, ep, tracker, held, prev_action)
    if rules.turn_potential:
        components = reward(state, new, completed, done, action, reason, val.valid, params)
    else:
        components = reward_v0(state, new, completed, done, action, reason, params)
    total = sum(components.values())
    if rules.full_tilt:
        lean, fore_aft = xp.arctan(full_tilt(turn_coef, mu_eff, xp)), xp.arctan(mu_eff)
    else:
        lean, fore_aft = xp.arctan(xp.abs(turn_coef)), 0.0
    return StepOutput(
        new,
        total,
        components,
        reason,
        applied,
        mu_eff,
        lean,
        scale,
        val,
        done,
        completed,
        projected,
        fore_aft,
        new_trig,
    )


def track_turn(
    state: TaskState,
    phys: Physical,
    valid: Scalar,
    reason: Scalar,
    params: TaskParams,
    xp: Any = None,
) -> tuple[TurnTracker, CompletedTurn | None, Scalar]:
    """(new tracker, the turn just completed, whether one completed).  A single skier
    gets None for the turn on the steps that complete none.

    A turn ends when β reaches ±0.9999 of the target amplitude, or when β reverses after
    passing MIN_TURN_FRACTION of it; on completion the direction flips and the trackers
    restart.
    """
    xp = xp or array_namespace(phys.v)
    running = _running_tracker(state, phys, valid, params, xp)
    d, amp_t = running.direction, state.episode.target_amplitude
    reached = d * phys.beta >= TURN_END_FRACTION * amp_t
    reversed_ = (d * (phys.beta - state.phys.beta) < 0.0) & (
        running.extreme >= MIN_TURN_FRACTION * amp_t
    )
    done = (reached | reversed_) & (reason == 0)
    if xp is FloatMath and not done:  # most scalar steps: only the running trackers move
        return running, None, done
    completed = _completed_turn(running, phys, xp)
    return _next_tracker(running, completed, phys, done, xp), completed, done


def _running_tracker(
    state: TaskState, phys: Physical, valid: Scalar, params: TaskParams, xp: Any
) -> TurnTracker:
    """The tracker with this step's motion added (extreme, lateral extent, distance, Φ and
    the time outside validity); the turn's start and the previous turn unchanged."""
    tr = state.tracker
    if params.rules.turn_potential:
        credit = progress_potential(state, phys, xp)
    else:
        credit = tr.credit
    return TurnTracker(
        tr.direction,
        tr.t0,
        tr.x0,
        xp.minimum(phys.y, tr.y_min),
        xp.maximum(phys.y, tr.y_max),
        tr.distance + 0.5 * (state.phys.v + phys.v) * params.dt,
        xp.maximum(tr.direction * phys.beta, tr.extreme),
        tr.full,
        credit,
        tr.invalid_time + params.dt * (1.0 - valid),
        tr.prev_full,
        tr.prev_amplitude,
        tr.prev_duration,
        tr.prev_span,
        tr.prev_dx,
        tr.count,
    )


def _completed_turn(tr: TurnTracker, phys: Physical, xp: Any) -> CompletedTurn:
    """The metrics of the turn that ``tr`` (moved to ``phys``) tracks, as if it ended now."""
    duration = phys.t - tr.t0
    return CompletedTurn(
        direction=tr.direction,
        amplitude=tr.extreme,
        duration=duration,
        dx=phys.x - tr.x0,
        span=tr.y_max - tr.y_min,
        mean_speed=tr.distance / duration,
        valid_fraction=xp.clip(1.0 - tr.invalid_time / duration, 0.0, 1.0),
        full=tr.full,
        prev_full=tr.prev_full,
        prev_amplitude=tr.prev_amplitude,
        prev_duration=tr.prev_duration,
        prev_span=tr.prev_span,
    )


def _next_tracker(
    tr: TurnTracker, completed: CompletedTurn, phys: Physical, done: Scalar, xp: Any
) -> TurnTracker:
    """Where ``done``: a new full turn the other way, starting at ``phys``, with
    ``completed`` as its previous turn (:func:`_new_turn`); elsewhere ``tr``.

    Few skiers complete a turn on a given step, so the NumPy path computes the new turn for
    those only and writes it into copies of ``tr``'s arrays; under JAX every skier goes
    through the ``where``s (the same formulas, so the same values where ``done``).
    """
    if xp is FloatMath:
        return _new_turn(tr, completed, phys) if done else tr
    if xp is not np:
        return TurnTracker(
            *(xp.where(done, a, b) for a, b in zip(_new_turn(tr, completed, phys), tr, strict=True))
        )
    idx = np.flatnonzero(done)
    if not idx.size:
        return tr
    pick = lambda f: f[idx] if np.ndim(f) else f  # noqa: E731
    new = _new_turn(tree_map(pick, tr), tree_map(pick, completed), tree_map(pick, phys))

    def put(old: np.ndarray, value: Any) -> np.ndarray:
        out = old.copy()
        out[idx] = value
        return out

    return TurnTracker(*(put(old, value) for old, value in zip(tr, new, strict=True)))


def _new_turn(tr: TurnTracker, completed: CompletedTurn, phys: Physical) -> TurnTracker:
    """The tracker of a new full turn the other way, starting at ``phys``, after ``tr``'s
    turn (with metrics ``completed``)."""
    return TurnTracker(
        direction=-tr.direction,
        t0=phys.t,
        x0=phys.x,
        y_min=phys.y,
        y_max=phys.y,
        distance=0.0,
        extreme=-tr.direction * phys.beta,
        full=1.0,
        credit=0.0,
        invalid_time=0.0,
        prev_full=tr.full,
        prev_amplitude=tr.extreme,
        prev_duration=completed.duration,
        prev_span=completed.span,
        prev_dx=completed.dx,
        count=tr.count + 1.0,
    )


def reset_state(
    params: TaskParams,
    options: dict[str, Any] | None,
    rng: Any,
    n: int | None = None,
    parsed: dict[str, tuple[str, Any]] | None = None,
) -> TaskState:
    """The initial :class:`TaskState` for ``options``, drawn with ``rng``."""
    values = draw_reset_values(params, options, rng, n, parsed)
    if n is not None:  # n skiers: (n,) arrays, also where every value is fixed
        values = {name: value + np.zeros(n) for name, value in values.items()}
    episode = Episode(*(values[name] for name in Episode._fields))
    return initial_state(params, episode, values["initial_speed"], values["initial_beta"])
