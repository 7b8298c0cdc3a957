"""The WedgeTurn task, one meaning per module; every public name is re-exported here.

- :mod:`~wedge_env.task.config`: every setting (kwarg, unit, range, reset option) and what
  a task version changes;
- :mod:`~wedge_env.task.state`: the state types;
- :mod:`~wedge_env.task.dynamics`: actions → held controls → balance → RK4 → validity →
  turn tracking → end (:func:`task_step`);
- :mod:`~wedge_env.task.reward`: the reward components;
- :mod:`~wedge_env.task.observe`: the observation as one table (:data:`OBSERVATION`);
- :mod:`~wedge_env.task.info`: the ``info`` of a reset and of a step.

The functions are pure functions of (state, action, params), shared by the scalar env
(:mod:`wedge_env.env`) and the batched env (:mod:`wedge_env.vector`).
"""

from __future__ import annotations

from wedge_env.physics import FloatMath
from wedge_env.task.config import (
    ACTION_MODES,
    ACTION_NAMES,
    KWARGS,
    MAX_EPISODE_STEPS,
    RESET_OPTIONS,
    TASK_VERSIONS,
    VERSIONS,
    RewardWeights,
    TaskParams,
    VersionRules,
    draw_reset_values,
    env_signature,
    kwarg_defaults,
    make_task_params,
    param,
    parse_reset_options,
    reward_weights,
)
from wedge_env.task.dynamics import (
    LEFT_CORRIDOR,
    MIN_TURN_FRACTION,
    STOPPED,
    TERMINATION_REASONS,
    TOO_FAST,
    TURNED_UPHILL,
    action_to_controls,
    balance,
    controls_to_action,
    hold_controls,
    initial_controls,
    initial_state,
    numeric_array,
    reset_state,
    task_step,
    terminate,
    track_turn,
    validity,
)
from wedge_env.task.info import info, reset_info
from wedge_env.task.observe import (
    MAX_TURN_ADVANCE_OBS,
    OBS_INDEX,
    OBS_NAMES,
    OBS_NAMES_V0,
    OBSERVATION,
    ObsEntry,
    obs_entry,
    obs_names,
    observation_bounds,
    observation_table,
    observe,
)
from wedge_env.task.reward import (
    REWARD_COMPONENTS,
    has_comparison,
    on_completed,
    progress_potential,
    reward,
    reward_v0,
    symmetry_error,
    turn_quality,
)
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

__all__ = [
    "ACTION_MODES",
    "ACTION_NAMES",
    "KWARGS",
    "LEFT_CORRIDOR",
    "MAX_EPISODE_STEPS",
    "MAX_TURN_ADVANCE_OBS",
    "MIN_TURN_FRACTION",
    "OBSERVATION",
    "OBS_INDEX",
    "OBS_NAMES",
    "OBS_NAMES_V0",
    "RESET_OPTIONS",
    "REWARD_COMPONENTS",
    "STOPPED",
    "TASK_VERSIONS",
    "TERMINATION_REASONS",
    "TOO_FAST",
    "TURNED_UPHILL",
    "VERSIONS",
    "CompletedTurn",
    "Episode",
    "FloatMath",
    "ObsEntry",
    "Physical",
    "RewardWeights",
    "StepOutput",
    "TaskParams",
    "TaskState",
    "TurnTracker",
    "Validity",
    "VersionRules",
    "action_to_controls",
    "balance",
    "controls_to_action",
    "draw_reset_values",
    "env_signature",
    "has_comparison",
    "hold_controls",
    "info",
    "initial_controls",
    "initial_state",
    "kwarg_defaults",
    "make_task_params",
    "numeric_array",
    "obs_entry",
    "obs_names",
    "observation_bounds",
    "observation_table",
    "observe",
    "on_completed",
    "param",
    "parse_reset_options",
    "progress_potential",
    "reset_info",
    "reset_state",
    "reward",
    "reward_v0",
    "reward_weights",
    "symmetry_error",
    "task_step",
    "terminate",
    "track_turn",
    "tree_map",
    "turn_quality",
    "validity",
]
