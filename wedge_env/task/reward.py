"""The reward: named components of one step (formulas in the env docstring).

:func:`reward` is v1's, :func:`reward_v0` WedgeTurn-v0's (kept so that v0 results re-run bit
for bit); :attr:`~wedge_env.task.config.VersionRules.turn_potential` picks one.  Both are
pure functions of (previous state, new state, completed turn, action, params).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from wedge_env.physics import FloatMath, Scalar, array_namespace
from wedge_env.task.config import TaskParams
from wedge_env.task.state import CompletedTurn, Episode, Physical, TaskState, tree_map

REWARD_COMPONENTS = {
    "v0": ("speed", "progress", "amplitude", "symmetry", "smoothness", "termination"),
    "v1": ("speed", "progress", "turn", "symmetry", "smoothness", "validity", "termination"),
}
REWARD_COMPONENTS["v2"] = REWARD_COMPONENTS["v1"]  # v2 changes the physics, not the reward


def _kernel(xp: Any, err: Scalar) -> Scalar:
    return xp.exp(-(err * err))


def reward(
    prev: TaskState,
    new: TaskState,
    completed: CompletedTurn,
    done: Scalar,
    action: Any,
    reason: Scalar,
    valid: Scalar,
    params: TaskParams,
) -> dict[str, Scalar]:
    """The v1 reward components of one step (formulas in the env docstring).

    Callable with hand-made states and turns.  ``done`` marks a completed turn; the
    progress potential Φ of the new state is ``new.tracker.credit`` (reset to 0 on a
    completed turn, when the Φ reached by the old turn is in ``completed``-step terms).
    """
    xp = array_namespace(new.phys.v)
    w, ep = params.reward, prev.episode
    dt = params.dt
    speed_match = _kernel(xp, (new.phys.v - ep.target_speed) / w.speed_sigma)
    # Progress: the potential Φ of the turn so far, telescoping within a turn; on a
    # completed turn the old turn's final Φ is paid and the new turn starts at Φ = 0.
    if xp is not FloatMath or done:
        credit = progress_potential(prev, new.phys, xp)
    else:
        credit = new.tracker.credit
    r_progress = w.progress * (credit - prev.tracker.credit)
    r_turn, r_symmetry = on_completed(_turn_terms, completed, ep, done, params, xp, 2)
    return {
        "speed": w.speed * dt * speed_match,
        "progress": r_progress,
        "turn": r_turn,
        "symmetry": r_symmetry,
        "smoothness": _smoothness(action, prev.prev_action, w.smoothness, xp),
        "validity": -w.validity * dt * (1.0 - valid),
        "termination": (reason > 0) * -w.termination,
    }


def on_completed(
    terms: Callable[..., tuple[Scalar, ...]],
    completed: CompletedTurn | None,
    episode: Episode,
    done: Scalar,
    params: TaskParams,
    xp: Any,
    count: int,
) -> tuple[Scalar, ...]:
    """``terms(completed, episode, params)`` where a turn is done, 0 elsewhere.

    Few skiers complete a turn on a given step, so the NumPy path evaluates the terms on
    those skiers only, and a single skier only on its completing steps.  Under JAX (no
    value-dependent shapes) the terms are evaluated for every skier and masked with ``where``:
    the same elementwise formulas, so the same values where ``done``.
    """
    if xp is FloatMath:
        return terms(completed, episode, params) if done else (0.0,) * count
    if xp is not np:
        return tuple(xp.where(done, v, 0.0) for v in terms(completed, episode, params))
    out = tuple(np.zeros(done.shape) for _ in range(count))
    idx = np.flatnonzero(done)
    if idx.size:
        pick = lambda f: f[idx] if np.ndim(f) else f  # noqa: E731
        values = terms(tree_map(pick, completed), tree_map(pick, episode), params)
        for o, v in zip(out, values, strict=True):
            o[idx] = v
    return out


def has_comparison(completed: CompletedTurn) -> Scalar:
    """Whether a completed turn pays a symmetry term: it and the turn before it are full."""
    return (completed.prev_full > 0.5) & (completed.full > 0.5)


def _turn_terms(
    completed: CompletedTurn, episode: Episode, params: TaskParams
) -> tuple[Scalar, ...]:
    """(turn, symmetry) reward of a completed v1 turn: w_turn Q and w_symmetry Q e^(−S)."""
    w = params.reward
    quality = turn_quality(completed, episode, params)
    sym = symmetry_error(completed, w.amplitude_sigma)
    compared = has_comparison(completed)
    return w.turn * quality, compared * (w.symmetry * quality * array_namespace(sym).exp(-sym))


def turn_quality(completed: CompletedTurn, episode: Episode, params: TaskParams) -> Scalar:
    """Q ∈ [0, 1] of a completed v1 turn: size, amplitude, speed and validity matched.

    Q = min(1, Δx/L*) · k_L(Δx) · k_β(β_ext) · k_v(V̄) · valid share, with the kernels
    k_L = exp(−((Δx − L*)/(σ_L L*))²), k_β = exp(−((β_ext − β*)/σ_β)²) and k_v of the speed
    term.  The factor min(1, Δx/L*) bounds the turn terms per metre of descent: they can
    pay at most (w_turn + w_symmetry)/L* per metre, whatever the turn frequency.
    """
    c = completed
    xp = array_namespace(c.dx)
    w = params.reward
    target_turn_length = episode.target_turn_length  # L*
    k_size = _kernel(xp, (c.dx - target_turn_length) / (w.size_sigma * target_turn_length))
    k_amp = _kernel(xp, (c.amplitude - episode.target_amplitude) / w.amplitude_sigma)
    k_speed = _kernel(xp, (c.mean_speed - episode.target_speed) / w.speed_sigma)
    share = xp.clip(c.dx / target_turn_length, 0.0, 1.0)
    return share * k_size * k_amp * k_speed * c.valid_fraction


def symmetry_error(completed: CompletedTurn, sigma: float) -> Scalar:
    """S: squared, scaled differences of this turn and the previous one (amplitude with
    σ_β, duration and lateral span relative to their means)."""
    c = completed
    mean_dur = 0.5 * (c.duration + c.prev_duration)
    mean_span = 0.5 * (c.span + c.prev_span)
    return (
        ((c.amplitude - c.prev_amplitude) / sigma) ** 2
        + ((c.duration - c.prev_duration) / (0.15 * mean_dur + 1e-9)) ** 2
        + ((c.span - c.prev_span) / (0.15 * mean_span + 0.05)) ** 2
    )


def _smoothness(action: Any, prev_action: Any, weight: float, xp: Any) -> Scalar:
    if xp is not FloatMath:  # a sum over axis 0 adds the rows in order, as the loop below does
        diff = action - prev_action
        return -weight * xp.sum(diff * diff, axis=0) / len(action)
    total = 0.0
    for a, p in zip(action, prev_action, strict=True):
        total += (a - p) * (a - p)
    return -weight * total / len(action)


def progress_potential(state: TaskState, phys: Physical, xp: Any) -> Scalar:
    """Φ = clip(min(φ_β, φ_x), 0, 1) of the current turn at ``phys``: φ_β = (dβ + β*)/(2β*)
    is how far β has swung, φ_x = (x − x0)/L* how far the turn has advanced."""
    ep, tr = state.episode, state.tracker
    phase_beta = (tr.direction * phys.beta + ep.target_amplitude) / (2.0 * ep.target_amplitude)
    phase_x = (phys.x - tr.x0) / ep.target_turn_length
    return xp.clip(xp.minimum(phase_beta, phase_x), 0.0, 1.0)


def _turn_terms_v0(
    completed: CompletedTurn, episode: Episode, params: TaskParams
) -> tuple[Scalar, ...]:
    """(progress payback, amplitude, symmetry) of a completed v0 turn."""
    xp = array_namespace(completed.amplitude)
    w = params.reward
    amp_t = episode.target_amplitude
    turn_speed = _kernel(xp, (completed.mean_speed - episode.target_speed) / w.speed_sigma)
    amp_match = _kernel(xp, (completed.amplitude - amp_t) / w.amplitude_sigma)
    has_prev = has_comparison(completed)
    shortfall = xp.maximum(amp_t - completed.amplitude, 0.0)
    sym = xp.exp(-symmetry_error(completed, w.amplitude_sigma))
    return (
        turn_speed * shortfall / amp_t,
        w.turn * turn_speed * amp_match,
        has_prev * (w.symmetry * turn_speed * amp_match * sym),
    )


def reward_v0(
    prev: TaskState,
    new: TaskState,
    completed: CompletedTurn,
    done: Scalar,
    action: Any,
    reason: Scalar,
    params: TaskParams,
) -> dict[str, Scalar]:
    """WedgeTurn-v0's reward components (kept for reproducibility; see its docstring)."""
    xp = array_namespace(new.phys.v)
    w, ep = params.reward, prev.episode
    amp_t = ep.target_amplitude
    speed_match = _kernel(xp, (new.phys.v - ep.target_speed) / w.speed_sigma)
    progress = speed_match * (prev.tracker.direction * (new.phys.beta - prev.phys.beta)) / amp_t
    short, r_amp, r_sym = on_completed(_turn_terms_v0, completed, ep, done, params, xp, 3)
    progress = progress - short
    return {
        "speed": w.speed * params.dt * speed_match,
        # capped at one full swing: a step that ends past a stop spins β (1/V in Eq. 12)
        "progress": w.progress * xp.clip(progress, -2.0, 2.0),
        "amplitude": r_amp,
        "symmetry": r_sym,
        "smoothness": _smoothness(action, prev.prev_action, w.smoothness, xp),
        "termination": (reason > 0) * -w.termination,
    }
