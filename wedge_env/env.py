"""WedgeTurn-v2 (and the earlier v1, v0): a Gymnasium env of alpine-skiing wedge turns."""

from __future__ import annotations

import inspect
import math
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from wedge_env.control_functions import critical_wedge_angle
from wedge_env.params import PAPER
from wedge_env.physics import SkiControls
from wedge_env.task import (
    ACTION_NAMES,
    TERMINATION_REASONS,
    StepOutput,
    TaskState,
    controls_to_action,
    env_signature,
    info,
    make_task_params,
    numeric_array,
    obs_mode,
    obs_names,
    observation_bounds,
    observe,
    parse_reset_options,
    reset_info,
    reset_state,
    task_step,
)


class WedgeTurnEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    A skier descends a plane slope in a wedge (snow plough) and links symmetric turns of a
    target size at a target speed.  The physics is the snow-machining model of Komissarov,
    "Mechanics of wedge turns in alpine skiing" (Sports Engineering, 2022): each ski, set
    at an angle of attack γ and an edge angle Ψ and carrying a share A_N of the skier's
    weight, cuts snow and feels a reaction N tanΨ n̂_s (Eq. 3) with a braking and a turning
    part.  The speed V, traverse angle β (from the fall line, counter-clockwise seen from
    above) and position (x down the fall line, y across it, to the skier's left when
    facing down) follow Eqs. 10, 12, 13, 14, integrated with classical RK4
    (``n_substeps`` per step) while the controls are held over the control interval
    ``dt``.  There is no snow friction and no air drag (Section 2.1).

    β increases in a *left* turn, which the *right* (outside) ski drives: loading,
    edging and side-slipping the right ski turns you left (Eq. 12).  The turn direction
    is part of the state: it flips when β reaches ±0.9999 of the target amplitude β*, or
    when β reverses after passing β*/2 (a turn completes).

    ## Action Space

    ``Box(-1, 1, (5,), float32)`` with ``action_mode="physical"`` (default).  An action u
    is the *commanded* stance, mapped linearly onto the controls:

    | Num | Action       | Control                     | u = −1 | u = +1      | Unit |
    |-----|--------------|-----------------------------|--------|-------------|------|
    | 0   | load_left    | A_N^(l), A_N^(r) = 1 − A_N^(l) (Eq. 8) | 0 | 1  | –    |
    | 1   | attack_left  | γ^(l) = −(u+1)/2 · γ_max    | 0      | −γ_max      | rad  |
    | 2   | attack_right | γ^(r) = (u+1)/2 · γ_max     | 0      | γ_max       | rad  |
    | 3   | edge_left    | Ψ^(l) = (u+1)/2 · Ψ_max     | 0      | Ψ_max       | rad  |
    | 4   | edge_right   | Ψ^(r) = (u+1)/2 · Ψ_max     | 0      | Ψ_max       | rad  |

    Both skis form a wedge (tips together): γ^(l) ≤ 0 ≤ γ^(r) (Eq. 5).  γ_max = 30° and
    Ψ_max = 45° leave room above the paper's γ_w = 20° and Ψ_m = κγ_w ≈ 34°.  With
    ``action_mode="paper"`` the action is ``Box(-1, 1, (3,), float32)``, the paper's
    parameterisation with a fixed wedge γ_w (``wedge_deg``) and leg angle Ψ_m
    (``leg_angle_deg``) shared between the skis (Eqs. 22, 23, 26, 27): u_0 → A_N^(l),
    u_1 → A_γ^(l), u_2 → A_Ψ^(l), each (u+1)/2.

    Finite out-of-range actions are clipped to [−1, 1]; NaN/inf, strings, complex values
    or a wrong shape raise ``ValueError`` and leave the state as it was.

    ## Physical limits (v1 and v2; none of them is in the paper, except v2's leg geometry)

    The skier holds controls (state, observed); each step they move towards the command:

    - **Side-slip floor** ``min_attack_deg`` = 3°: |γ| ≥ γ_min on each ski.  Eq. 5's sgn γ
      jumps at γ = 0, where the turning coefficient A_N tanΨ appears with no braking, a
      frictionless "carve" the flat-plank model cannot describe (Section 4: real skis are
      shaped; a 1.6 m ski with a 14 m sidecut radius turns its edge by L/(2R) ≈ 3° from tip
      to waist, so below ≈ 3° the flat-edge assumption fails).  The textbook's inside ski
      goes to γ = 0 only with Ψ = 0 (no force), so the floor barely changes it.
    - **Rate limits** ``max_load_rate`` = 2 /s, ``max_attack_rate_deg`` = 75 °/s,
      ``max_edge_rate_deg`` = 120 °/s: each control moves by at most rate·dt per step.
      They sit well above the rates of the paper's textbook at its set-up (a full
      weight transfer takes 0.5 s), so from the paper's start the textbook runs
      unchanged (a test checks it); from a random mid-turn start its first steps are
      rate limited.
    - **Leg geometry** (v2): for straight legs the angle between them is Ψ_m ≈ Ψ^(l) +
      Ψ^(r) (Section 3, Fig. 4), and Eq. 29 puts Ψ_m = κγ_w with κ ≳ 1 (tips touching at
      κ = 1, apart above), γ_w = γ^(r) − γ^(l).  An edge sum below the wedge would cross
      the tips.  Where the held controls (after the floor and the rate limits) ask for
      that, the tips touch and stop the wedge opening and the edges flattening further:
      both attacks shrink by the same factor onto the edge sum (not below
      ``min_attack_deg``), and where the floor still exceeds it both edges rise equally
      to meet it (at most Ψ_max).  ``info["geometry_projected"]`` marks the steps whose
      command broke the geometry.  Paper mode keeps to it by construction where
      ``leg_angle_deg`` ≥ ``wedge_deg`` + ``min_attack_deg`` (defaults: κ = 1.67, 33.4° ≥
      23°); there the projection never acts.  v0/v1 accept crossed tips
      (:func:`~wedge_env.task.geometry_violation_share` measures how often a rollout asks
      for them).
    - **Balance** ``max_lean_deg`` = 33.4°: the snow reaction per unit weight is
      cos α (k̂ + Σ A_N tanΨ n̂_s) (Eqs. 3, 7).  Its tangential part has T (the turning
      sum of Eq. 12) across the direction of motion and μ_eff (the braking of Eq. 37)
      along it.  v1 limits the across part, atan|T|; v2 the full tilt atan hypot(T,
      μ_eff) (``info["lean"]``; its fore-aft part atan μ_eff is ``info["lean_fore_aft"]``):
      a full symmetric braking wedge has T = 0 but tilts backwards by atan μ_eff.  Above
      the limit both skis release off their edges, tanΨ → s tanΨ with the s that puts the
      tilt at the limit (``info["balance_scale"]``).  The number is an assumed human
      limit, of the order of the paper's leg angle κγ_w = 33.4° (Section 3) that v1
      borrowed, not a measured one; the paper's textbook leans at most 26.6° (v1) / 28.0°
      (v2).
    - **Validity** (measured, and costed by the reward): the paper assumes that skis and
      centre of mass share one velocity (Section 2.1).  A ski of length L_s = ``ski_length``
      (1.6 m) yawing at ω = dβ/dt side-slips at V sin γ + ω s along it; where
      |ω| L_s/2 > V|sin γ| part of it slips the other way.  ``info["reversed_slip"]`` is
      that part, weighted by each ski's cutting force A_N tanΨ; a step is valid
      (``info["valid"]``) where it is at most ``max_reversed_slip`` = 0.2 and the radius
      R = V/|ω| (Eq. 39, ``info["turn_radius"]``) is at least L_s.  v2 counts each ski's
      own yaw: ski i points at β + γ^(i), so it yaws at ω_i = dβ/dt + dγ^(i)/dt (dγ/dt:
      the change of its held attack over the step), and its reversed part uses ω_i
      (``info["reversed_slip"]``; v1's ω = dβ/dt measure is ``info["reversed_slip_path"]``).
      v2 also puts the near-carving regime outside validity: the paper assumes that the
      cutting force dominates the ski–snow Coulomb friction it neglects (Section 2.1), and
      its Discussion puts turns "with small angle of attack, approaching pure carving"
      outside the model ("the bending and twisting of skis may become crucial ...
      Coulomb's friction").  A step whose μ_eff (Eq. 37) is below ``min_cutting_mu`` =
      0.04 is invalid: the order of ski–snow gliding friction coefficients (a few
      hundredths), and below the paper's own transition wedge, μ_eff = sin(γ_w/2)
      tan(κγ_w/2) ≈ 0.049 (0.05 would put 7 % of the paper textbook's steps outside).
      ``info`` reports each part: ``valid_radius``, ``valid_slip``, ``valid_cutting`` and
      their conjunction ``valid``.  The paper's textbook stays valid (v2: 99.6 % of steps,
      v1: 100 %); the validity of the baselines and the exploit rules is in
      results/audit/comparison.md.

    ## Observation Space

    ``Box(low, high, (16,), float32)`` (v0: the first 9 entries).  v2 observes each entry
    divided by its scale (a power of two, so :func:`~wedge_env.task.physical_obs` and
    ``obs_entry(obs, name, params)`` recover the physical float32 values bit for bit),
    which puts the entries of real turns at order 0.1–1 and spreads the task entries over
    their ranges: a network needs no running normalisation (VecNormalize), whose
    statistics of entries held constant in training blow up any other task.  v0/v1
    observe the physical values; the bounds below are physical (v2's Box: ÷ scale).
    ``range_obs=True`` (v2) observes (value − centre) / spread instead, fixed numbers from
    known ranges (:data:`~wedge_env.task.RANGE_OBS`: the task distribution's ranges of α,
    V* and L* map onto [−1, 1], β's range is ±β_m, the held controls' their action
    ranges), which spreads the task entries over the distribution; physical values come
    back to within float32 rounding.

    | Num | Observation       | Min       | Max      | Unit  | v2 scale |
    |-----|-------------------|-----------|----------|-------|----------|
    | 0 | speed V | 0 | max_speed | m/s | 8 |
    | 1 | speed error V − V* | −max_speed | max_speed | m/s | 4 |
    | 2 | sin β | −1 | 1 | – | 1 |
    | 3 | cos β | −1 | 1 | – | 1 |
    | 4 | dβ/dt (Eq. 12, at the new state under the last controls) | −ω_max | ω_max | rad/s | 2 |
    | 5 | lateral position y | −w | w | m | 8 |
    | 6 | turn direction (+1 left, −1 right) | −1 | 1 | – | 1 |
    | 7 | target amplitude β* | 0 | 85° | rad | 1 |
    | 8 | slope angle α | 0 | π/4 | rad | 0.25 |
    | 9 | target turn length L* | 1 | 30 | m | 8 |
    | 10 | turn advance x − x_turn start | 0 | 100 | m | 8 |
    | 11 | held load A_N^(l) | 0 | 1 | – | 1 |
    | 12 | held γ^(l) | −γ_max | 0 | rad | 0.5 |
    | 13 | held γ^(r) | 0 | γ_max | rad | 0.5 |
    | 14 | held Ψ^(l) | 0 | Ψ_max | rad | 0.5 |
    | 15 | held Ψ^(r) | 0 | Ψ_max | rad | 0.5 |

    ω_max = g max_α(sin α + T_max cos α) / stop_speed over α ∈ (0°, 45°], with T_max =
    min(tan Ψ_max, tan max_lean), bounds |dβ/dt| = g|F|/V (Eqs. 12, 20) while the episode
    runs (the bound is set by the slowest running speed, so it is far above the rates
    of real turns); w is ``corridor_half_width``; in paper mode
    γ_max = γ_w, Ψ_max = Ψ_m.
    Values beyond the bounds (at termination, or a turn advance over 100 m) are clipped.

    ``range_obs=True``: entry = (value − centre) / spread.

    | Num | Centre | Spread | Unit | From |
    |-----|--------|--------|------|------|
    | 0 | 3 | 0.5 | m/s | V* range of the distribution |
    | 1 | 0 | 0.5 | m/s | half the V* range |
    | 2 | 0 | 0.6428 | – | ±sin β_m (paper: β_m = 40°) |
    | 3 | 0.883 | 0.117 | – | [cos β_m, 1] |
    | 4 | 0 | 0.9308 | rad/s | 2β_m V*/L* at the centres: a turn's mean rate |
    | 5 | 0 | 1.202 | m | L* tan β_m / π: a sine path's amplitude |
    | 6 | 0 | 1 | – | ±1 |
    | 7 | 0.6981 | 0.1745 | rad | β_m ± 10° (the distribution holds β_m) |
    | 8 | 0.1396 | 0.03491 | rad | slope range of the distribution |
    | 9 | 4.5 | 0.5 | m | L* range of the distribution |
    | 10 | 2.25 | 2.25 | m | [0, L*] at the centre |
    | 11 | 0.5 | 0.5 | – | [0, 1] |
    | 12 | -0.2618 | 0.2618 | rad | [−γ_max, 0] at the default γ_max |
    | 13 | 0.2618 | 0.2618 | rad | [0, γ_max] at the default γ_max |
    | 14 | 0.3927 | 0.3927 | rad | [0, Ψ_max] at the default Ψ_max |
    | 15 | 0.3927 | 0.3927 | rad | [0, Ψ_max] at the default Ψ_max |

    ## Rewards

    The sum of named components (weights in ``reward_weights``, ``info["reward_<name>"]``).
    k_v(V) = exp(−((V − V*)/σ_v)²), σ_v = 0.75 m/s.  A completed turn has extreme |β|
    β_ext, x-advance Δx, mean speed V̄ and a valid share (its valid seconds ÷ duration).

    | Component  | Per step                                                         |
    |------------|------------------------------------------------------------------|
    | speed      | w_speed · dt · k_v(V)                                            |
    | progress   | w_progress · (Φ' − Φ), Φ = clip(min(φ_β, φ_x), 0, 1) of the turn |
    | turn       | on a completed turn: w_turn · Q                                  |
    | symmetry   | on a completed full turn after another: w_symmetry · Q · exp(−S) |
    | smoothness | −w_smoothness · mean((u_t − u_{t−1})²), on the clipped action    |
    | validity   | −w_validity · dt on a step outside validity                      |
    | termination| −w_termination on termination                                   |

    φ_β = (dβ + β*)/(2β*) is how far the turn has swung (d its direction), φ_x = Δx/L*
    how far it has advanced: progress pays the swing only as fast as the turn advances
    down the hill, and Φ restarts at 0 with each turn, so it sums to at most min(1, Δx/L*)
    per turn.  Q = min(1, Δx/L*) · k_L(Δx) · k_β(β_ext) · k_v(V̄) · valid share, with
    k_L = exp(−((Δx − L*)/(0.25 L*))²) and k_β = exp(−((β_ext − β*)/5°)²).  S compares
    this turn with the previous one: ((Δβ_ext/5°)² + (ΔT/(0.15 T̄))² + (Δspan/(0.15 s̄ +
    0.05 m))², T the duration, span the lateral extent).  Defaults: w_speed = w_progress
    = 1, w_turn = w_symmetry = w_validity = 2, w_smoothness = 0.1, w_termination = 10.

    What an optimiser can get: 1 per second for the speed, and for turns at most
    (w_progress + w_turn + w_symmetry)/L* = 5/L* per metre of descent, whatever the turn
    frequency; only turns of the target size, amplitude and speed that stay valid collect
    it.  A turn of half the size earns ≈ 0.5 progress and < 2 % of the turn terms; a
    straight wedge earns the speed term and one half swing.  results/audit/comparison.md
    (``make audit``) gives the returns, turn sizes and validity of the textbooks, the scripted
    baselines and the exploit rules.

    ## Starting State

    V = ``initial_speed``, x = y = 0, β = ``initial_beta_deg`` or, if None, uniform in
    ±0.9999 β*.  The first turn heads away from the side β starts on.  The held controls
    start at a symmetric wedge (the paper's transition stance, A_γ = A_Ψ = 1/2) with the
    load that balances it, F = 0 (Eq. 20), clipped to [0, 1].  v2 (physical mode) raises
    both edges where that load clips (steep slopes), to the edge Ψ at which the loaded
    ski alone balances, cos γ tan Ψ = tan α |sin β0|, up to min(Ψ_max, max_lean); so at the
    defaults (β* = 40°) the first step has dβ/dt = 0 on every slope up to 45° (v1: up to
    24.7°; at 30° it starts turning at −0.2 rad/s).

    ## Episode End

    Termination (``info["termination_reason"]``): ``"stopped"`` (V < ``stop_speed`` at
    any RK4 stage), ``"turned_uphill"`` (|β| ≥ 90° at any RK4 stage),
    ``"left_corridor"`` (|y| > ``corridor_half_width``), ``"too_fast"`` (V >
    ``max_speed``).  Leaving validity does not end the episode (it costs reward: ending
    it made exploration timid in v0's trials).  Truncation: ``max_episode_steps`` = 1500
    at registration (30 s at dt = 0.02 s, about 20 turns of 4.5 m at 3 m/s).

    ## Info

    Every step: ``t, x, y, speed, beta, beta_dot, turn_direction, load_left, load_right,
    gamma_left, gamma_right, psi_left, psi_right`` (the controls applied, after the balance
    release), ``mu_eff, lean, balance_scale, turn_radius, reversed_slip, valid,
    turns_completed`` and ``reward_<component>``; v2 adds ``lean_fore_aft``,
    ``geometry_projected``, ``reversed_slip_path`` (v1's measure), ``valid_radius``,
    ``valid_slip`` and ``valid_cutting``.  On a step that completes a turn:
    ``turn_direction_done, turn_beta_extreme, turn_duration, turn_dx, turn_lateral_span,
    turn_mean_speed, turn_valid_fraction``.  On termination: ``termination_reason``.

    ## Arguments

    | Argument | Default | Meaning |
    |----------|---------|---------|
    | render_mode | None | "human" (pygame window) or "rgb_array" |
    | task_version | "v1" | task version, "v0" or "v1" or "v2" |
    | slope_deg | 7.0 | slope inclination α (paper: 7°), (0°, 45°] |
    | target_speed | 3.0 | V* (paper: ≈ 3 m/s), (0 m/s, max_speed) |
    | initial_speed | 3.0 | V0, (stop_speed, max_speed] |
    | target_amplitude_deg | 40.0 | β* (the paper's β_m = 40°), [1°, 85°] |
    | target_turn_length | 4.5 | L*, x-advance per turn (paper: ≈ 4.5 m), (1 m, 30 m] |
    | initial_beta_deg | None | β0, (-90°, 90°); None: uniform in ±0.9999 β* |
    | feasible_tasks | False | only feasible tasks (α, V*, L*; wedge_env.region), False or True |
    | range_obs | False | v2: observe (value − centre)/spread by known ranges, False or True |
    | dt | 0.02 | control interval, [0.001 s, 0.1 s] |
    | n_substeps | 1 | RK4 sub-steps per control interval, [1, 100], an integer |
    | corridor_half_width | 6.0 | w, \\|y\\| beyond it ends the episode, (0 m, 1000 m] |
    | stop_speed | 0.3 | V below it ends the episode, (0.001 m/s, 10 m/s] |
    | max_speed | 15.0 | V above it ends the episode, (stop_speed, 100 m/s] |
    | max_lean_deg | 33.4 | balance: largest tilt of the reaction (assumed), (1°, 80°] |
    | max_lateral_accel_g | 0.6 | v0 balance: limit on g\\|F\\| (Eq. 20), (0 g, 100 g] |
    | max_load_rate | 2.0 | largest \\|dA_N/dt\\|, (0 /s, 1e+06 /s] or inf |
    | max_attack_rate_deg | 75.0 | largest \\|dγ/dt\\| per ski, (0°/s, 1e+06°/s] or inf |
    | max_edge_rate_deg | 120.0 | largest \\|dΨ/dt\\| per ski, (0°/s, 1e+06°/s] or inf |
    | min_attack_deg | 3.0 | smallest \\|γ\\| of each ski (side-slip), [0°, 10°] |
    | ski_length | 1.6 | L_s, for the validity measure, (0.5 m, 2.5 m] |
    | max_reversed_slip | 0.2 | validity: largest reversed-slip share, [0, 0.5] |
    | min_cutting_mu | 0.04 | v2 validity: smallest μ_eff (Eq. 37), ~ ski–snow friction, [0, 1] |
    | action_mode | "physical" | "physical" (5 actions) or "paper" (3) |
    | max_attack_deg | 30.0 | γ_max, physical mode, (0°, 90°) |
    | max_edge_deg | 45.0 | Ψ_max, physical mode, (0°, 80°] |
    | wedge_deg | 20.0 | γ_w, paper mode (Eq. 22), (0°, 90°) |
    | leg_angle_deg | 33.4 | Ψ_m, paper mode (Eq. 29), (0°, 80°] |
    | reward_weights | None | dict overriding :class:`~wedge_env.task.RewardWeights` fields |

    Version-specific arguments: v1 and v2 ignore ``max_lateral_accel_g``, v0 and v1
    ``min_cutting_mu``; v0 ignores
    ``max_lean_deg``, ``target_turn_length``, ``ski_length`` and ``max_reversed_slip`` (its
    reward, balance limit and observation are v0's) and starts with the rate limits off and
    ``min_attack_deg = 0``, which you may still set.

    Domain randomisation: an episode quantity (``slope_deg, target_speed, initial_speed,
    target_amplitude_deg, target_turn_length, initial_beta_deg``) given as a ``(low,
    high)`` pair, e.g. ``gym.make("WedgeTurn-v1", slope_deg=(5, 9))``, is drawn uniformly
    with ``self.np_random`` at every reset, autoreset included.  The same names are reset
    ``options`` (a number or a (low, high) pair) for one episode.  An unknown name or an
    out-of-range value raises ``ValueError`` naming it and its range; a refused reset
    leaves the state and ``np_random`` unchanged.

    ## Version History

    * v2: the default id (``wedge_env.ENV_ID``; ``WedgeTurnEnv()`` without
      ``task_version`` still builds v1).  Issue 19's physics, each a field of
      :class:`~wedge_env.task.VersionRules`: the held controls keep to the paper's leg
      geometry (Section 3, Eq. 29 with κ ≥ 1: the tips touch); validity uses each ski's
      own yaw dβ/dt + dγ/dt and puts μ_eff < ``min_cutting_mu`` (near carving) outside
      the model; the lean limit acts on the full tilt of the snow reaction, the fore-aft
      braking part included; the reset stance is balanced on every slope; the observation
      is scaled by documented powers of two (no VecNormalize needed).  Reward, spaces'
      shapes, rates and defaults are v1's.  Scalar and native vector envs agree bit for
      bit; v1 and v0 re-run bit for bit on their recorded trajectories.
      ``WedgeTurnRandomized-v2`` (:mod:`wedge_env.grid`) is v2 drawing slope, V* and L*
      per episode; in 0.7.0, before any release, it changed to draw only tasks where the
      fitted textbook is feasible and valid (``feasible_tasks=True``, slope 6–10°).
    * v1: the default until v2.  The task sets the turn size (``target_turn_length``, x-advance per
      turn, observed); progress is a per-turn potential capped by the x-advance and the
      turn terms are weighted by the turn's size, so the reward per metre of descent is
      bounded and v0's optimum (many sub-ski-length turns at the 0.6 g cap) no
      longer pays.  Balance is a lean limit on the snow reaction (was: |F| ≤ 0.6 g, which
      includes gravity); every control is rate limited and held as state (observed);
      γ ≥ 3° removes Eq. 5's sgn γ jump; a model-validity measure is reported and costed.
      dt is limited to [0.001, 0.1] s and n_substeps to 100.  Observation 9 → 16 entries.
      The scalar and native vector envs agree bit for bit.
    * v0: initial release.  ``gym.make("WedgeTurn-v0")`` still gives it
      (``task_version="v0"``), bit for bit on its recorded trajectories, so that v0
      results can be re-run; only a terminating step that ends past a stop inside the RK4
      step now reports a physical V and β and pays at most one full swing of progress
      (v0 paid a large negative progress there at a coarse dt); dt > 0.1 s and n_substeps > 100 are
      refused.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.params = make_task_params(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / self.params.dt)}
        self.dt = self.params.dt
        k = self.params.action_dim
        self.action_names = ACTION_NAMES[self.params.action_mode]
        self.obs_names = obs_names(self.params)
        self.action_space = spaces.Box(-1.0, 1.0, (k,), np.float32)
        low, high = observation_bounds(self.params)
        self._obs_mode = obs_mode(self.params)
        self._obs_low, self._obs_high = low, high
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._state: TaskState | None = None
        self._last: StepOutput | None = None
        self._trail: list[tuple[float, float]] = []
        self._return = 0.0
        self._renderer = None

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        # Every option is checked before the seed is applied or anything is drawn: a
        # refused reset leaves the state and np_random as they were.
        parsed = parse_reset_options(self.params, options, None)
        super().reset(seed=seed)
        self._state = reset_state(self.params, options, self.np_random, parsed=parsed)
        self._last = None
        self._trail = [(0.0, 0.0)]
        self._return = 0.0
        if self.render_mode == "human":
            self.render()
        return self._observe(), reset_info(self._state)

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._state is None:
            raise ResetNeeded("Cannot call WedgeTurnEnv.step() before reset(); call reset() first.")
        if self._last is not None and self._last.reason > 0:
            raise ResetNeeded(
                "The episode has terminated "
                f"({TERMINATION_REASONS[self._last.reason]}); call reset() before step()."
            )
        u = self._validated_action(action)
        out = task_step(self._state, u, self.params)
        self._state = out.state
        self._last = out
        self._return += out.reward
        if self.render_mode is not None:
            self._trail.append((out.state.phys.x, out.state.phys.y))
        groups = info(out, self.params)
        step_info = groups[0][0]
        for entries, where in groups[1:]:
            if where:
                step_info.update(entries)
        if self.render_mode == "human":
            self.render()
        return self._observe(), float(out.reward), bool(out.reason > 0), False, step_info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode at initialization, e.g. gym.make("WedgeTurn-v1", '
                'render_mode="rgb_array")'
            )
            return None
        if self._renderer is None:
            from wedge_env.rendering import Renderer

            self._renderer = Renderer(self.params, self.render_mode, self.metadata["render_fps"])
        return self._renderer.render(self._state, self._last, self._trail, self._return)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        """Pickle and deepcopy without the pygame renderer (made again on render())."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def get_keys_to_action(self) -> dict[tuple[str, ...], np.ndarray]:
        """Gentle keyboard controls for :func:`gymnasium.utils.play.play` (see
        :func:`wedge_env.play.main`): ``a`` turn left, ``d`` turn right, ``s`` brake (a wider,
        more edged wedge), ``w`` glide (a narrow, flat wedge); ``a``/``d`` with ``s`` turn
        and brake.  No key holds a wedge that keeps the speed on the default slope.

        A left turn loads and edges the right (outside) ski, 70 % of the weight at 15° of
        attack and 22° of edge, the inside ski nearly flat at 4°: a gentler version of the
        paper's controls at the fall line (Eqs. 22–34: 80 %, 20°, 33°), so that a held key
        turns at about 0.25 g and takes ~3 s to turn uphill from a traverse.
        """
        return {keys: action for keys, action in self._key_actions().items() if keys}

    def _key_actions(self) -> dict[tuple[str, ...], np.ndarray]:
        p, kappa = self.params, PAPER.kappa
        deg = math.radians
        # The current episode's slope; before the first reset, the configured slope (the
        # middle of its range where each episode draws it).
        if self._state is not None:
            slope = float(self._state.episode.slope)
        else:
            slope = float(np.mean(p.setting("slope")))
        hold = critical_wedge_angle(slope, kappa) / 2.0  # Eq. 41: constant speed down

        def act(load_l, g_l, g_r, psi_l, psi_r):
            controls = SkiControls(load_l, -deg(g_l), deg(g_r), deg(psi_l), deg(psi_r))
            return np.clip(controls_to_action(controls, p), -1, 1).astype(np.float32)

        h = math.degrees(hold)
        left, right = act(0.3, 4, 15, 3, 22), act(0.7, 15, 4, 22, 3)
        return {
            (): act(0.5, h, h, kappa * h, kappa * h),
            ("a",): left,
            ("d",): right,
            ("s",): act(0.5, 1.6 * h, 1.6 * h, 2.2 * h, 2.2 * h),
            ("w",): act(0.5, 0.5 * h, 0.5 * h, 0.5 * h, 0.5 * h),
            ("a", "s"): act(0.3, 8, 20, 8, 28),
            ("d", "s"): act(0.7, 20, 8, 28, 8),
        }

    @property
    def noop(self) -> np.ndarray:
        """The action of no key in :meth:`get_keys_to_action` (a speed-holding wedge)."""
        return self._key_actions()[()]

    # -- helpers ----------------------------------------------------------------------------
    @property
    def state(self) -> TaskState | None:
        """The current :class:`TaskState` (read-only view; None before reset)."""
        return self._state

    def _observe(self) -> np.ndarray:
        assert self._state is not None
        return observe(self._state, self._obs_low, self._obs_high, self._obs_mode)

    def _validated_action(self, action: Any) -> list[float]:
        k = self.params.action_dim
        a = numeric_array(action)
        if a is None:
            raise ValueError(f"action must be a real numeric array of shape ({k},), got {action!r}")
        if a.shape != (k,):
            raise ValueError(f"action must have shape ({k},), got shape {a.shape}")
        u = a.astype(np.float64).tolist() if a.dtype.kind != "f" else a.tolist()
        for i, value in enumerate(u):
            if -1.0 <= value <= 1.0:
                continue
            if not math.isfinite(value):
                raise ValueError(
                    f"action[{i}] ({self.action_names[i]}) is {value}; actions must be finite"
                )
            u[i] = 1.0 if value > 1.0 else -1.0
        return u


WedgeTurnEnv.__init__.__signature__ = env_signature(  # type: ignore[attr-defined]
    inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD),
    inspect.Parameter("render_mode", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=None),
)

__all__ = ["WedgeTurnEnv"]
