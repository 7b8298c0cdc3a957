"""The state types of the task: what a step reads and writes, split by meaning.

A :class:`TaskState` holds Python floats for one skier, or NumPy arrays of shape ``(N,)``
for N skiers (component-first); :func:`tree_map` maps a function over such trees.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from wedge_env.physics import Scalar, SkiControls


class Physical(NamedTuple):
    """The skier: time, Eqs. 10–14's state, and dβ/dt (Eq. 12) under the last controls."""

    t: Scalar
    v: Scalar
    beta: Scalar
    x: Scalar
    y: Scalar
    beta_dot: Scalar


class Episode(NamedTuple):
    """The episode's task, drawn at reset."""

    slope: Scalar
    target_speed: Scalar
    target_amplitude: Scalar
    target_turn_length: Scalar


class TurnTracker(NamedTuple):
    """The current turn and the previous completed one."""

    #: +1 while turning left (β increasing), −1 while turning right.
    direction: Scalar
    t0: Scalar
    x0: Scalar
    y_min: Scalar
    y_max: Scalar
    distance: Scalar  # ∫V dt over the turn, for its mean speed
    extreme: Scalar  # max of direction·β over the turn
    full: Scalar  # 1.0 if the turn started from an extreme, else 0.0
    credit: Scalar  # v1 progress potential Φ reached so far
    invalid_time: Scalar  # v1: seconds outside validity in this turn
    prev_full: Scalar  # 1.0 if the previous completed turn was full, else (or none yet) 0.0
    prev_amplitude: Scalar  # extreme of the previous completed turn (0: none yet)
    prev_duration: Scalar
    prev_span: Scalar
    prev_dx: Scalar  # x-advance of the previous completed turn (0: none yet)
    count: Scalar


class TaskState(NamedTuple):
    """Everything the task evolves, split by meaning.  ``controls`` are the controls the
    skier holds (after the attack floor and the rate limits); ``prev_action`` the last
    clipped action (a k-tuple, or a (k, N) array)."""

    phys: Physical
    episode: Episode
    tracker: TurnTracker
    controls: SkiControls
    prev_action: Any


def tree_map(fn: Callable[..., Any], *trees: Any) -> Any:
    """Apply ``fn`` leaf by leaf over equally shaped :class:`TaskState` trees (NamedTuples
    nest; ``prev_action`` is one leaf)."""
    first = trees[0]
    if isinstance(first, tuple) and hasattr(first, "_fields"):
        return type(first)(*(tree_map(fn, *parts) for parts in zip(*trees, strict=True)))
    return fn(*trees)


class Validity(NamedTuple):
    """The model-validity measure of a step and its parts (see :func:`validity`)."""

    radius: Scalar
    reversed_slip: Scalar  # v2: from each ski's own yaw; v1: from the path's (= path)
    valid: Scalar
    reversed_slip_path: Scalar  # the v1 measure, ω = dβ/dt for both skis
    valid_radius: Scalar  # R ≥ ski length
    valid_slip: Scalar  # reversed_slip ≤ max_reversed_slip
    valid_cutting: Scalar  # v2: μ_eff ≥ min_cutting_mu (v1: always)


class CompletedTurn(NamedTuple):
    """Metrics of a completed turn (meaningless where the turn is not done)."""

    direction: Scalar
    amplitude: Scalar  # extreme |β| reached
    duration: Scalar
    dx: Scalar
    span: Scalar
    mean_speed: Scalar
    valid_fraction: Scalar
    full: Scalar  # the turn started from an extreme
    prev_full: Scalar  # the previous completed turn was full (else: none to compare with)
    prev_amplitude: Scalar
    prev_duration: Scalar
    prev_span: Scalar


class StepOutput(NamedTuple):
    """Result of :func:`task_step`; ``completed`` holds where ``turn_done``."""

    state: TaskState
    reward: Scalar
    components: dict[str, Scalar]
    reason: Scalar  # int code into TERMINATION_REASONS
    controls: SkiControls  # applied over the step (after the balance release)
    mu_eff: Scalar
    lean: Scalar
    balance_scale: Scalar
    validity: Validity
    turn_done: Scalar
    completed: CompletedTurn | None  # None: a single skier completed no turn
    #: v2: the held command broke the leg geometry and was projected onto it.
    geometry_projected: Scalar = False
    #: v2: the fore-aft part atan μ_eff of the snow reaction's tilt (``lean`` is the full).
    lean_fore_aft: Scalar = 0.0
    #: (sin β, cos β) of the new state (None: not computed), for the observation and the
    #: next step.
    beta_trig: tuple[Scalar, Scalar] | None = None
