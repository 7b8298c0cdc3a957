"""WedgeTurn-v0's reward ranks policies as it did at v0's release (hand-written policies)."""

from __future__ import annotations

import numpy as np
import pytest
from _policies import drifting_turner, half_turn_wiggler, speed_holding_turner, straight_wedge

from wedge_env.env import WedgeTurnEnv
from wedge_env.task import REWARD_COMPONENTS

SEEDS = (0, 1, 2)


def mean_return(make_policy, **env_kwargs) -> float:
    env = WedgeTurnEnv(task_version="v0", **env_kwargs)
    returns = []
    for seed in SEEDS:
        obs, _ = env.reset(seed=seed)
        policy = make_policy(env.params, np.random.default_rng(seed))
        total = 0.0
        for _ in range(1500):  # the registered time limit
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total += reward
            if terminated or truncated:
                break
        returns.append(total)
    return float(np.mean(returns))


@pytest.fixture(scope="module")
def returns() -> dict[str, float]:
    return {
        "turner": mean_return(lambda p, rng: speed_holding_turner(p)),
        "drifting_turner": mean_return(lambda p, rng: drifting_turner(p)),
        "wiggler": mean_return(lambda p, rng: half_turn_wiggler(p)),
        "straight": mean_return(lambda p, rng: straight_wedge(p)),
        "neutral": mean_return(lambda p, rng: lambda obs: np.zeros(5, np.float32)),
        "random": mean_return(lambda p, rng: lambda obs: rng.uniform(-1, 1, 5).astype(np.float32)),
    }


def test_linked_turns_far_above_straight_wedge(returns):
    assert returns["turner"] > 2.0 * returns["straight"]


def test_straight_wedge_far_above_neutral_and_random(returns):
    assert returns["straight"] > returns["neutral"] + 20.0
    assert returns["neutral"] > returns["random"]


def test_holding_speed_beats_drifting(returns):
    assert returns["turner"] > returns["drifting_turner"] + 20.0


def test_half_amplitude_wiggles_do_not_pay(returns):
    # Quick turns reversing at half the target amplitude net a quarter of a full turn's
    # progress and no amplitude or symmetry reward.
    assert returns["wiggler"] < 0.5 * returns["turner"]
    assert returns["turner"] > returns["wiggler"] + 50.0


def test_reward_is_sum_of_weighted_components():
    env = WedgeTurnEnv(task_version="v0", initial_beta_deg=-39.99)
    obs, _ = env.reset(seed=0)
    policy = speed_holding_turner(env.params)
    for _ in range(300):
        obs, reward, terminated, _, info = env.step(policy(obs))
        assert reward == pytest.approx(sum(info[f"reward_{c}"] for c in REWARD_COMPONENTS["v0"]))
        assert not terminated


def test_weights_scale_components():
    base = WedgeTurnEnv(task_version="v0", initial_beta_deg=-39.99)
    double = WedgeTurnEnv(
        task_version="v0",
        initial_beta_deg=-39.99,
        reward_weights={"speed": 2.0, "progress": 0.0, "turn": 4.0},
    )
    pb, pd = speed_holding_turner(base.params), speed_holding_turner(double.params)
    ob, _ = base.reset(seed=0)
    od, _ = double.reset(seed=0)
    for _ in range(200):
        ob, _, _, _, ib = base.step(pb(ob))
        od, _, _, _, id_ = double.step(pd(od))
        assert id_["reward_speed"] == pytest.approx(2.0 * ib["reward_speed"])
        assert id_["reward_progress"] == 0.0
        assert id_["reward_amplitude"] == pytest.approx(2.0 * ib["reward_amplitude"])
