"""The native vector env through ``gym.make_vec``: the three autoreset modes, what Gymnasium's
``make_vec`` refuses for a ``vector_entry_point`` (and the working spelling of each), and the
vector wrappers on the native env.  The oracle is ``SyncVectorEnv`` over scalar envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from _oracles import ATOL, StressPolicy, assert_infos_equal
from gymnasium.vector import AutoresetMode

import wedge_env  # noqa: F401  (registers the ids)
from wedge_env.vector import WedgeTurnVectorEnv


@pytest.mark.parametrize("mode", ["NextStep", "same_step", AutoresetMode.DISABLED])
def test_make_vec_takes_every_autoreset_mode_as_a_keyword(mode):
    env = gym.make_vec("WedgeTurn-v1", 2, vectorization_mode="vector_entry_point",
                       autoreset_mode=mode)  # fmt: skip
    assert isinstance(env, WedgeTurnVectorEnv)
    assert env.metadata["autoreset_mode"] in AutoresetMode
    assert env.metadata["autoreset_mode"] is env.autoreset_mode


def test_disabled_equals_sync_with_the_users_resets():
    n, kw = 6, {"max_episode_steps": 60}
    mode = AutoresetMode.DISABLED
    ref = gym.make_vec("WedgeTurn-v1", n, vectorization_mode="sync",
                       vector_kwargs={"autoreset_mode": mode}, **kw)  # fmt: skip
    nat = gym.make_vec("WedgeTurn-v1", n, autoreset_mode=mode, **kw)
    policy = StressPolicy(nat.params, n, seed=3)
    obs_r, _ = ref.reset(seed=5)
    np.testing.assert_array_equal(nat.reset(seed=5)[0], obs_r)
    ended = 0
    for _ in range(200):
        a = policy(obs_r)
        obs_r, r_r, te_r, tr_r, i_r = ref.step(a)
        obs_n, r_n, te_n, tr_n, i_n = nat.step(a)
        np.testing.assert_allclose(obs_n, obs_r, rtol=0, atol=ATOL)
        np.testing.assert_allclose(r_n, r_r, rtol=0, atol=ATOL)
        np.testing.assert_array_equal(te_n, te_r)
        np.testing.assert_array_equal(tr_n, tr_r)
        assert_infos_equal(i_r, i_n)
        assert "final_obs" not in i_n
        done = te_r | tr_r
        if done.any():
            ended += int(done.sum())
            with pytest.raises(gym.error.ResetNeeded, match="reset_mask"):
                nat.step(a)  # refused, and the state is unchanged
            obs_r, info_r = ref.reset(options={"reset_mask": done.copy()})
            obs_n, info_n = nat.reset(options={"reset_mask": done.copy()})
            np.testing.assert_array_equal(obs_n, obs_r)
            assert_infos_equal(info_r, info_n)
    assert ended > n, ended  # terminations and truncations both went through a user reset


def test_make_vec_refusals_for_a_vector_entry_point_and_their_spellings():
    """Gymnasium 1.x refuses ``vector_kwargs`` and ``wrappers`` for a vector_entry_point
    before the env is built; the keyword, the sync mode and the vector wrappers work."""
    with pytest.raises(gym.error.Error, match="only through kwargs"):
        gym.make_vec("WedgeTurn-v1", 2, vector_kwargs={"autoreset_mode": "SameStep"})
    with pytest.raises(gym.error.Error, match="wrappers"):
        gym.make_vec("WedgeTurn-v1", 2, wrappers=[gym.wrappers.ClipAction])
    sync = gym.make_vec("WedgeTurn-v1", 2, vectorization_mode="sync",
                        wrappers=[gym.wrappers.ClipAction],
                        vector_kwargs={"autoreset_mode": "SameStep"})  # fmt: skip
    assert sync.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    native = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.wrappers.vector.ClipAction(gym.make_vec("WedgeTurn-v1", 2, max_episode_steps=5))
    )
    native.reset(seed=0)
    for _ in range(5):
        *_, info = native.step(np.full((2, 5), 3.0, np.float32))
    assert info["_episode"].all() and info["episode"]["l"].tolist() == [5, 5]


def test_a_bad_autoreset_mode_names_the_valid_ones():
    with pytest.raises(ValueError, match=r"autoreset_mode must be .*NextStep"):
        WedgeTurnVectorEnv(autoreset_mode="bogus")
