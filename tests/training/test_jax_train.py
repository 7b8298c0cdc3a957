"""rejax training (``wedge_env.training.jax_train``) and its exported policy
(``wedge_env.agents.jax_policy``), loaded by ``load_run`` like an SB3 run.

The export tests build rejax-shaped parameters with NumPy and need no JAX.  The JAX tests
(skipped without the ``[jax]`` extra) train once: a tiny PPO (8 envs × 32 steps, 3 chunks,
50-step episodes) that a SIGTERM ends after its second chunk; the compile takes most of
their time.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml

from wedge_env.agents.jax_policy import POLICY, MLPPolicy, ObsStats, export_policy, policy_from_npz
from wedge_env.agents.run import CHECKSUMS, CONFIG, checksums_text, load_run, verify_checksums
from wedge_env.training.hyperparams import HYPERPARAMS_DIR, read_hyperparams

HAS_JAX = all(importlib.util.find_spec(m) is not None for m in ("jax", "rejax", "gymnax"))
needs_jax = pytest.mark.skipif(not HAS_JAX, reason="needs the [jax] extra (jax, gymnax, rejax)")
OBS, ACT = 16, 5  # WedgeTurn-v1's observation and action sizes


def fake_actor(algo: str, rng: np.random.Generator, hidden=(8, 8)) -> dict:
    """rejax's actor parameter tree (GaussianPolicy / SquashedGaussianPolicy), random."""
    sizes, features = [OBS, *hidden], {}
    for i, (a, b) in enumerate(itertools.pairwise(sizes)):
        features[f"Dense_{i}"] = {"kernel": rng.normal(size=(a, b)), "bias": rng.normal(size=b)}
    head = {"kernel": rng.normal(size=(hidden[-1], ACT)), "bias": rng.normal(size=ACT)}
    log_std = (
        rng.normal(size=ACT)
        if algo == "ppo"
        else {"kernel": rng.normal(size=(hidden[-1], ACT)), "bias": rng.normal(size=ACT)}
    )
    return {"params": {"features": features, "action_mean": head, "action_log_std": log_std}}


class RMS:
    def __init__(self, rng: np.random.Generator) -> None:
        self.mean, self.var = rng.normal(size=OBS), rng.uniform(0.5, 2.0, size=OBS)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_export_round_trip(algo: str) -> None:
    """policy.npz holds the network, its head and the statistics; predict is the mean action
    of rejax's head (clipped for PPO, tanh-squashed for SAC) after rejax's normalisation."""
    rng = np.random.default_rng(0)
    params, rms = fake_actor(algo, rng), RMS(rng)
    data = export_policy(algo, params, rms, "tanh", -np.ones(ACT), np.ones(ACT))
    policy, stats = policy_from_npz(data, Path(POLICY))
    assert isinstance(policy, MLPPolicy) and isinstance(stats, ObsStats)
    obs = rng.normal(size=(5, OBS)).astype(np.float32)
    x = (obs - rms.mean) / np.sqrt(rms.var + 1e-8)
    p = params["params"]
    for i in range(2):
        x = np.tanh(x @ p["features"][f"Dense_{i}"]["kernel"] + p["features"][f"Dense_{i}"]["bias"])
    mean = x @ p["action_mean"]["kernel"] + p["action_mean"]["bias"]
    expected = np.clip(mean, -1, 1) if algo == "ppo" else np.tanh(mean)
    action, _ = policy.predict(stats.normalize_obs(obs))
    np.testing.assert_allclose(action, expected, rtol=1e-5, atol=1e-5)
    assert action.dtype == np.float32 and action.shape == (5, ACT)
    single, _ = policy.predict(stats.normalize_obs(obs[0]))
    assert single.shape == (ACT,)
    noisy, _ = policy.predict(stats.normalize_obs(obs), deterministic=False)
    assert np.all(np.abs(noisy) <= 1) and not np.allclose(noisy, action)


def test_bad_policy_file_is_refused() -> None:
    data = export_policy(
        "ppo",
        fake_actor("ppo", np.random.default_rng(1)),
        None,
        "relu",
        -np.ones(ACT),
        np.ones(ACT),
    )
    with pytest.raises(ValueError, match="not a rejax policy"):
        policy_from_npz(data[: len(data) // 2], Path(POLICY))
    with pytest.raises(ValueError, match="activation"):
        export = export_policy(
            "ppo",
            fake_actor("ppo", np.random.default_rng(1)),
            None,
            "gelu",
            -np.ones(ACT),
            np.ones(ACT),
        )
        policy_from_npz(export, Path(POLICY))


def hand_made_run(folder: Path, **config_entries: object) -> Path:
    """A rejax run folder as jax_train writes it, without training (``config_entries`` added
    to its config.yaml)."""
    folder.mkdir()
    data = export_policy(
        "ppo",
        fake_actor("ppo", np.random.default_rng(2)),
        RMS(np.random.default_rng(3)),
        "swish",
        -np.ones(ACT),
        np.ones(ACT),
    )
    (folder / POLICY).write_bytes(data)
    config = {"library": "rejax", "algo": "ppo", "env_id": "WedgeTurn-v1", "env_kwargs": {},
              **config_entries}  # fmt: skip
    (folder / CONFIG).write_text(yaml.safe_dump(config))
    (folder / CHECKSUMS).write_text(checksums_text(folder, [CONFIG, POLICY]))
    return folder


def test_load_run_reads_a_rejax_run(tmp_path: Path) -> None:
    """load_run returns the rejax run as a RunPolicy with predict; a changed policy.npz or a
    folder without sums is refused by name."""
    run = load_run(hand_made_run(tmp_path / "run"))
    env = run.make_env()
    obs, _ = env.reset(seed=0)
    action, _ = run.predict(obs)
    assert env.action_space.contains(action) and run.algo == "ppo"
    env.step(action)
    data = bytearray((tmp_path / "run" / POLICY).read_bytes())
    data[-10] ^= 1
    (tmp_path / "run" / POLICY).write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"policy\.npz: SHA-256 differs"):
        load_run(tmp_path / "run")
    (tmp_path / "run" / CHECKSUMS).unlink()
    with pytest.raises(ValueError, match="SHA256SUMS is missing"):
        load_run(tmp_path / "run")


def test_missing_jax_is_one_line(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from wedge_env.training import jax_train
    from wedge_env.training.cli import UserError

    real, extra = importlib.util.find_spec, {"jax", "rejax", "gymnax"}
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n in extra else real(n, *a)
    )
    # before anything imports jax, so that this is the path with the [jax] extra or without it
    with pytest.raises(UserError, match=r"^jax is not installed: pip install 'wedge-env\[jax\]'$"):
        jax_train.main(jax_train.JaxTrainArgs(out=tmp_path))
    assert not any(tmp_path.iterdir())


TINY = {
    "num_envs": 8,
    "num_steps": 32,
    "num_minibatches": 2,
    "num_epochs": 1,
    "agent_kwargs": {"activation": "swish", "hidden_layer_sizes": [16, 16]},
}


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """A 3-chunk PPO run that SIGTERM stops after chunk 2 (the signal arrives between chunks,
    as it would during one: the chunk ends, then the policy is saved)."""
    from wedge_env.training.jax_train import JaxTrainArgs, main

    out = tmp_path_factory.mktemp("jax_train")
    args = JaxTrainArgs(
        algo="ppo",
        total_timesteps=3 * 256,
        chunks=3,
        eval_episodes=2,
        checkpoint_every=1,
        out=out,
        name="run",
        hyperparams=json.dumps(TINY),
        env_kwargs=json.dumps({"max_episode_steps": 50}),
    )
    seen: dict = {}

    def after(n: int, progress: object) -> None:
        seen[n] = progress
        if n == 2:
            os.kill(os.getpid(), signal.SIGTERM)

    status = main(args, after=after)
    return {"status": status, "folder": out / "run", "args": args, "progress": seen[2]}


@needs_jax
def test_run_folder_after_sigterm(trained: dict) -> None:
    """SIGTERM: exit 128 + 15 after the running chunk, the policy saved; config, sums,
    evaluations, best/ and one checkpoint per chunk, each folder verified by its sums."""
    folder = trained["folder"]
    assert trained["status"] == 128 + signal.SIGTERM
    config = yaml.safe_load((folder / CONFIG).read_text())
    result = config["result"]
    assert config["library"] == "rejax" and result["stopped_by"] == "SIGTERM"
    # the shipped hyper-parameter file by its place in the package, not a machine path
    assert config["hyperparams_file"] == "wedge_env/training/hyperparams/rejax_ppo.yml"
    assert result["num_timesteps"] == 2 * 256 and result["compile_s"] > 0 < result["train_s"]
    verify_checksums(folder)
    listed = (folder / CHECKSUMS).read_text()
    assert all(name in listed for name in (CONFIG, POLICY, "evaluations.npz"))
    with np.load(folder / "evaluations.npz", allow_pickle=False) as ev:
        assert ev["timesteps"].tolist() == [256, 512] and ev["results"].shape == (2, 2)
        assert np.all(np.diff(ev["wall_s"]) > 0)
    assert sorted(p.name for p in (folder / "checkpoints").iterdir()) == ["256", "512"]
    for sub in [folder / "best", *(folder / "checkpoints").iterdir()]:
        verify_checksums(sub)
        load_run(sub)
    assert not list(folder.glob(".*"))  # no staging folder left


@needs_jax
def test_loaded_policy_is_rejax_mean_action(trained: dict) -> None:
    """load_run's predict equals rejax's deterministic action (the Gaussian's mean, clipped)
    on the trained state, normalisation included, to float32 rounding."""
    import jax
    import jax.numpy as jnp

    from wedge_env.training.evaluate import rollout
    from wedge_env.training.jax_train import check_args, make_algo, make_env

    args = trained["args"]
    setup = check_args(args)
    algo, _ = make_algo(args, setup, *make_env(args.env_id, setup.env_kwargs))
    ts = trained["progress"].ts
    run = load_run(trained["folder"])
    env = run.make_env()
    obs = np.stack([env.reset(seed=s)[0] for s in range(6)])
    x = algo.normalize_obs(ts.obs_rms_state, jnp.asarray(obs))
    mean = algo.actor.apply(ts.actor_ts.params, x, method=lambda m, o: m._action_dist(o).mean())
    expected = np.clip(np.asarray(jax.device_get(mean)), -1, 1)
    np.testing.assert_allclose(run.predict(obs)[0], expected, rtol=1e-4, atol=1e-5)
    episodes = rollout(run, run.env_id, run.env_kwargs, [1000, 1001])  # evaluate's rollout
    assert [len(e["valid"]) for e in episodes] == [50, 50]


@needs_jax
def test_sac_replay_buffer_samples_the_stored_entries_uniformly() -> None:
    """jax_train's SAC keeps rejax's buffer but draws each minibatch with ``randint`` over the
    stored entries (with replacement, as SB3's buffer does): no slot past the stored ones,
    every stored one drawn about equally often, and a cost that does not grow with the
    buffer (rejax's own ``sample`` is a weighted choice over every slot)."""
    import jax
    import jax.numpy as jnp

    from wedge_env.jax_env import WedgeTurnJax
    from wedge_env.training.jax_train import sac_class

    env = WedgeTurnJax()
    algo = sac_class().create(env=env, env_params=env.default_params, buffer_size=1000)
    buffer = algo.init_state(jax.random.PRNGKey(0)).replay_buffer
    stored = 40
    batch = jax.tree.map(lambda a: jnp.zeros((stored, *a.shape[1:]), a.dtype), buffer.data)
    batch = batch._replace(reward=jnp.arange(stored, dtype=buffer.data.reward.dtype))
    buffer = buffer.extend(batch)
    assert int(buffer.num_entries) == stored
    drawn = np.concatenate(
        [
            np.asarray(buffer.sample(256, k).reward)
            for k in jax.random.split(jax.random.PRNGKey(1), 40)
        ]
    )
    counts = np.bincount(drawn.astype(int), minlength=stored)
    assert len(counts) == stored  # only the stored slots (their rewards are 0..39)
    expected = drawn.size / stored  # 256: a binomial count's std is about 16
    assert counts.min() > expected - 80 and counts.max() < expected + 80
    jaxpr = str(jax.make_jaxpr(lambda b, k: b.sample(256, k))(buffer, jax.random.PRNGKey(2)))
    assert not {"sort", "top_k", "cumsum"} & set(re.findall(r"[a-z_]+", jaxpr))


@needs_jax
def test_sac_export_matches_rejax() -> None:
    """SAC's squashed head: the export of a fresh rejax SAC actor acts as its mean action."""
    import jax
    import jax.numpy as jnp
    import rejax

    from wedge_env.jax_env import WedgeTurnJax
    from wedge_env.training.jax_train import exported

    env = WedgeTurnJax()
    algo = rejax.SAC.create(
        env=env,
        env_params=env.default_params,
        hidden_layer_sizes=(16,),
        normalize_observations=True,
    )
    ts = algo.init_state(jax.random.PRNGKey(0))
    policy, stats = policy_from_npz(exported("sac", "relu", algo, ts), Path(POLICY))
    obs = np.random.default_rng(0).normal(size=(4, OBS)).astype(np.float32)
    x = algo.normalize_obs(ts.obs_rms_state, jnp.asarray(obs))
    mean = algo.actor.apply(ts.actor_ts.params, x, method=lambda m, o: m._action_dist(o).mean())
    np.testing.assert_allclose(
        policy.predict(stats.normalize_obs(obs))[0], np.tanh(mean), rtol=1e-4, atol=1e-5
    )


def test_a_run_trained_with_action_repeat_decides_every_k_steps(tmp_path: Path) -> None:
    """config.yaml's action_repeat: load_run's predict decides on every k-th call per row and
    repeats that action in between; episode_start restarts a row's count; the comparison
    records the interval."""
    from wedge_env.training.evaluate import Policy

    run = load_run(hand_made_run(tmp_path / "run", action_repeat=3))
    assert run.action_repeat == 3
    calls = []
    network = run.model.predict
    run.model.predict = lambda obs, *a: (calls.append(np.array(obs)), network(obs, *a))[1]
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(7, 2, OBS))
    actions = [run.predict(obs[i], episode_start=np.array([i == 0, i == 4]))[0] for i in range(7)]
    np.testing.assert_array_equal(actions[1], actions[0])
    np.testing.assert_array_equal(actions[2], actions[0])
    assert not np.array_equal(actions[3][0], actions[2][0])  # row 0: its 4th step decides
    np.testing.assert_array_equal(actions[4][0], actions[3][0])
    assert not np.array_equal(actions[4][1], actions[3][1])  # row 1: restarted at step 4
    assert len(calls) == 4  # steps 0, 3 (row 0), 4 (row 1), 6 (row 0)
    assert Policy("r", "run", run, "WedgeTurn-v1", {}).decision_interval == 3
    plain = load_run(hand_made_run(tmp_path / "plain"))
    assert plain.action_repeat == 1 and Policy("p", "run", plain, "x", {}).decision_interval == 1


@needs_jax
def test_action_repeat_steps_the_env_k_times_and_stops_at_the_episodes_end() -> None:
    """ActionRepeat's step is k steps of the env with the same action: the same state, the
    rewards (and each reward component) summed; a step that ends the episode inside the k
    leaves the state where it ended."""
    import jax
    import jax.numpy as jnp

    from wedge_env.training.jax_train import make_env

    env, params = make_env("WedgeTurnRandomized-v2", {})
    repeated, params4 = make_env("WedgeTurnRandomized-v2", {}, 3)
    assert params4 == params and repeated.action_space(params).shape == (5,)
    key = jax.random.PRNGKey(3)
    _, state = env.reset_env(key, params)
    action = jnp.array([0.3, -0.2, 0.5, 0.1, -0.4])
    step = jax.jit(env.step_env)
    s, total, parts = state, 0.0, {}
    for _ in range(3):
        obs, s, r, _, info = step(key, s, action, params)
        total += float(r)
        for k, v in info.items():
            parts[k] = parts.get(k, 0.0) + float(v) if k.startswith("reward_") else v
    obs3, s3, r3, done3, info3 = jax.jit(repeated.step_env)(key, state, action, params)
    assert int(s3.time) == 3 and not bool(done3)
    np.testing.assert_allclose(np.asarray(obs3), np.asarray(obs), atol=1e-6)
    np.testing.assert_allclose(float(r3), total, rtol=1e-5)
    for k, v in parts.items():
        np.testing.assert_allclose(np.asarray(info3[k], float), np.asarray(v, float), atol=1e-6)
    near_end = state.replace(time=jnp.asarray(params.max_steps_in_episode - 1, jnp.int32))
    _, s_end, r_end, d_end, i_end = jax.jit(repeated.step_env)(key, near_end, action, params)
    _, s_one, r_one, *_ = step(key, near_end, action, params)
    assert bool(d_end) and bool(i_end["truncated"])
    assert int(s_end.time) == params.max_steps_in_episode
    np.testing.assert_allclose(float(r_end), float(r_one), rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(s_end.task.phys.x), np.asarray(s_one.task.phys.x))


@needs_jax
def test_bad_hyperparams_and_a_missing_device_are_one_line(tmp_path: Path) -> None:
    """Refused before any compile or run folder: a key rejax does not know, an uneven PPO
    batch, an activation the export cannot run, a GPU that JAX does not have."""
    import jax

    from wedge_env.training.cli import UserError
    from wedge_env.training.jax_train import JaxTrainArgs, device_of, main

    for hp, message in ((
        {"no_such_key": 1}, "refused it"), ({"num_minibatches": 7}, "refused it"),
        ({"agent_kwargs": {"activation": "gelu"}}, "activation must be one of"),
        ({"action_repeat": 0}, "action_repeat must be an int >= 1"),
        ({"action_repeat": 2.5}, "action_repeat must be an int >= 1"),
    ):  # fmt: skip
        with pytest.raises(UserError, match=message):
            main(JaxTrainArgs(out=tmp_path, hyperparams=json.dumps(hp)))
    assert not any(tmp_path.iterdir())
    if not any(d.platform == "gpu" for d in jax.devices()):
        with pytest.raises(UserError, match="--device gpu: no such JAX backend"):
            device_of("gpu")


@needs_jax
def test_a_linear_learning_rate_schedule_decays_to_zero_over_the_runs_updates() -> None:
    """``learning_rate_schedule: linear``: optax's schedule in rejax's learning_rate, from the
    entry's rate at update 0 to 0 after every update of the whole run (not of one chunk);
    an unknown schedule is refused before any compile."""
    from wedge_env.training.cli import UserError
    from wedge_env.training.jax_train import JaxTrainArgs, check_args, make_algo, make_env

    hp = {**TINY, "learning_rate": 0.002, "learning_rate_schedule": "linear"}
    args = JaxTrainArgs(total_timesteps=10 * 256, chunks=5, hyperparams=json.dumps(hp))
    setup = check_args(args)
    algo, chunk = make_algo(args, setup, *make_env(args.env_id, setup.env_kwargs))
    updates = 10 * TINY["num_epochs"] * TINY["num_minibatches"]  # 10 iterations of 8 × 32
    assert chunk == 2 * 256
    assert float(algo.learning_rate(0)) == pytest.approx(0.002)
    assert float(algo.learning_rate(updates // 2)) == pytest.approx(0.001)
    assert float(algo.learning_rate(updates)) == 0.0
    bad = JaxTrainArgs(hyperparams=json.dumps({"learning_rate_schedule": "cosine"}))
    with pytest.raises(UserError, match="learning_rate_schedule must be one of"):
        check_args(bad)


@needs_jax
def test_the_evaluation_runs_on_eval_env_id(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--eval-env-id: trained on the distribution, evaluated on the paper task's id (the run's
    env kwargs kept), recorded in config.yaml; an id of another version is refused first."""
    from wedge_env.training import jax_train
    from wedge_env.training.cli import UserError

    with pytest.raises(UserError, match="--eval-env-id WedgeTurn-v1: its observation_space"):
        jax_train.main(jax_train.JaxTrainArgs(out=tmp_path, env_id="WedgeTurnRandomized-v2",
                                              eval_env_id="WedgeTurn-v1"))  # fmt: skip
    with pytest.raises(UserError, match="--eval-env-id Pendulum-v1: not a WedgeTurn env"):
        jax_train.main(jax_train.JaxTrainArgs(out=tmp_path, eval_env_id="Pendulum-v1"))
    assert not any(tmp_path.iterdir())
    seen = []
    real = jax_train.evaluate_policy

    def recorded(policy, config, seed, episodes, env_id=None):
        seen.append((config["env_id"], env_id, config["env_kwargs"]))
        return real(policy, config, seed, episodes, env_id)

    monkeypatch.setattr(jax_train, "evaluate_policy", recorded)
    args = jax_train.JaxTrainArgs(
        env_id="WedgeTurnRandomized-v2", eval_env_id="WedgeTurn-v2", total_timesteps=256,
        chunks=1, eval_episodes=2, checkpoint_every=0, out=tmp_path, name="run",
        hyperparams=json.dumps({**TINY, "finetune": None}),  # the entry's, switched off
        env_kwargs=json.dumps({"max_episode_steps": 50}),
    )  # fmt: skip
    assert jax_train.main(args) == 0
    # the distribution's entry decides every 0.04 s: its env kwargs, then --env-kwargs
    entry = read_hyperparams(HYPERPARAMS_DIR / "rejax_ppo.yml", "WedgeTurnRandomized-v2")
    # the run's own id (its defaults) and the id it is evaluated on
    assert seen == [
        ("WedgeTurnRandomized-v2", "WedgeTurn-v2", {**entry["env_kwargs"], "max_episode_steps": 50})
    ]
    config = yaml.safe_load((tmp_path / "run" / "config.yaml").read_text())
    assert (config["env_id"], config["eval_env_id"]) == ("WedgeTurnRandomized-v2", "WedgeTurn-v2")


#: A finetune stage of one chunk on the default dt, after TINY's two on the distribution's.
FINETUNE = {"total_timesteps": 256, "num_steps": 16, "gamma": 0.99,
            "env_kwargs": {"dt": 0.02, "n_substeps": 1, "max_episode_steps": 40}}  # fmt: skip


@needs_jax
def test_a_finetune_stage_goes_on_from_the_first(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``finetune``: after the first stage's chunks, chunks of the second stage's env and
    keys, numbered and counted on; each policy's config.yaml (checkpoints, best/, the final)
    names the env its stage ran on, and the evaluation skis each with it."""
    from wedge_env.training import jax_train

    seen = []
    real = jax_train.evaluate_policy

    def recorded(policy, config, seed, episodes, env_id=None):
        seen.append(config["env_kwargs"])
        return real(policy, config, seed, episodes, env_id)

    monkeypatch.setattr(jax_train, "evaluate_policy", recorded)
    args = jax_train.JaxTrainArgs(
        env_id="WedgeTurnRandomized-v2", total_timesteps=512, chunks=2, eval_episodes=1,
        checkpoint_every=1, out=tmp_path, name="run",
        hyperparams=json.dumps({**TINY, "finetune": FINETUNE}),
    )  # fmt: skip
    assert jax_train.main(args) == 0
    first = read_hyperparams(HYPERPARAMS_DIR / "rejax_ppo.yml", "WedgeTurnRandomized-v2")
    second = {**first["env_kwargs"], **FINETUNE["env_kwargs"]}
    assert seen == [first["env_kwargs"]] * 2 + [second]
    folder = tmp_path / "run"
    with np.load(folder / "evaluations.npz", allow_pickle=False) as ev:
        assert ev["timesteps"].tolist() == [256, 512, 768]
        # the default task's steps: 2 a decision in the first stage (dt 0.04), 1 in the second
        assert ev["env_steps"].tolist() == [512, 1024, 1280]
    config = yaml.safe_load((folder / CONFIG).read_text())
    assert config["env_kwargs"] == second and config["stage"] == "finetune"
    assert config["n_timesteps"] == 768 == config["result"]["num_timesteps"]
    assert config["hyperparams"]["finetune"] == FINETUNE
    for steps, kwargs in ((256, first["env_kwargs"]), (512, first["env_kwargs"]), (768, second)):
        sub = yaml.safe_load((folder / "checkpoints" / str(steps) / CONFIG).read_text())
        assert sub["env_kwargs"] == kwargs and ("stage" in sub) == (steps == 768)
    last_first = (folder / "checkpoints" / "512" / POLICY).read_bytes()
    assert (folder / POLICY).read_bytes() != last_first  # the second stage trained
    run = load_run(folder)
    assert run.env_kwargs == second and len(run.predict(run.make_env().reset(seed=0)[0])[0]) == 5


@needs_jax
def test_a_signal_in_the_first_stages_last_chunk_ends_the_run_before_the_finetune(
    tmp_path: Path,
) -> None:
    """SIGTERM during the first stage's last chunk: no second stage is compiled or run, and
    the saved policy's config.yaml is the first stage's (its env, no ``stage``)."""
    from wedge_env.training import jax_train

    args = jax_train.JaxTrainArgs(
        env_id="WedgeTurnRandomized-v2", total_timesteps=512, chunks=2, eval_episodes=1,
        checkpoint_every=0, out=tmp_path, name="run",
        hyperparams=json.dumps({**TINY, "finetune": FINETUNE}),
    )  # fmt: skip

    def after(n: int, progress: object) -> None:
        if n == 2:
            os.kill(os.getpid(), signal.SIGTERM)

    assert jax_train.main(args, after=after) == 128 + signal.SIGTERM
    config = yaml.safe_load((tmp_path / "run" / CONFIG).read_text())
    first = read_hyperparams(HYPERPARAMS_DIR / "rejax_ppo.yml", "WedgeTurnRandomized-v2")
    assert config["env_kwargs"] == first["env_kwargs"] and "stage" not in config
    assert config["result"]["num_timesteps"] == 512
    assert load_run(tmp_path / "run").env_kwargs == first["env_kwargs"]


@needs_jax
def test_the_finetune_stage_carries_the_networks_and_statistics_over() -> None:
    """The second stage's train state: the first's actor and critic weights, observation and
    reward statistics and step count; its own envs (the second stage's time limit) and a
    new optimiser state."""
    import jax

    from wedge_env.training import jax_train as jt

    args = jt.JaxTrainArgs(env_id="WedgeTurnRandomized-v2", total_timesteps=256,
                        hyperparams=json.dumps({**TINY, "finetune": FINETUNE}))  # fmt: skip
    setup = jt.check_args(args)
    algos = [
        jt.make_algo(args, s, *jt.make_env(args.env_id, s.env_kwargs))[0] for s in setup.stages
    ]
    assert (
        algos[1].env_params.max_steps_in_episode == 40 != algos[0].env_params.max_steps_in_episode
    )
    first = algos[0].init_state(jax.random.PRNGKey(3))
    stats, moved = first.obs_rms_state, jax.tree.map(lambda x: x + 1, first.actor_ts.opt_state)
    first = first.replace(global_step=first.global_step + 512,
                          obs_rms_state=stats.replace(count=stats.count + 7),
                          actor_ts=first.actor_ts.replace(opt_state=moved))  # fmt: skip
    second = jt.carried_over(algos[1], first)

    def same(a: object, b: object) -> bool:
        return all(jax.tree.leaves(jax.tree.map(lambda x, y: np.array_equal(x, y), a, b)))

    assert same(second.actor_ts.params, first.actor_ts.params)
    assert same(second.critic_ts.params, first.critic_ts.params)
    assert same(second.obs_rms_state, first.obs_rms_state) and int(second.global_step) == 512
    assert same(second.rew_rms_state, first.rew_rms_state)
    fresh = algos[1].init_state(jax.random.PRNGKey(5))
    assert same(second.actor_ts.opt_state, fresh.actor_ts.opt_state)  # Adam's moments at 0


@needs_jax
@pytest.mark.parametrize(
    ("algo", "finetune", "message"),
    [
        ("sac", FINETUNE, "rejax PPO only"),
        ("ppo", [1], "must be a mapping of entry keys"),
        ("ppo", {"env_kwargs": {"dt": 0.02}}, "needs total_timesteps, an int >= 1"),
        ("ppo", {**FINETUNE, "log_std_init": -1.0}, "log_std_init cannot change"),
        ("ppo", {**FINETUNE, "normalize_observations": False}, "normalize_observations cannot"),
        ("ppo", {**FINETUNE, "num_envs": 16}, "num_envs cannot change"),
        ("ppo", {**FINETUNE, "action_repeat": 2}, "action_repeat cannot change"),
        ("ppo", {**FINETUNE, "learning_rate_schedule": "cosine"}, "learning_rate_schedule must"),
        ("ppo", {**FINETUNE, "num_minibatches": 7}, "refused it"),
        ("ppo", {**FINETUNE, "env_kwargs": {"dt": -1.0}}, "refused them"),
    ],
)
def test_a_bad_finetune_stage_is_refused_before_training(
    tmp_path: Path, algo: str, finetune: object, message: str
) -> None:
    from wedge_env.training.cli import UserError
    from wedge_env.training.jax_train import JaxTrainArgs, main

    args = JaxTrainArgs(algo=algo, env_id="WedgeTurnRandomized-v2", out=tmp_path,
                        hyperparams=json.dumps({"finetune": finetune}))  # fmt: skip
    with pytest.raises(UserError, match=message):
        main(args)
    assert not any(tmp_path.iterdir())


@needs_jax
def test_a_finetune_stage_whose_env_acts_otherwise_is_refused(tmp_path: Path) -> None:
    """The networks carry over, so the second stage's env must observe and act alike: paper
    mode's 3 actions after physical mode's 5 are refused before any compile."""
    from wedge_env.training.cli import UserError
    from wedge_env.training.jax_train import JaxTrainArgs, main

    finetune = {**FINETUNE, "env_kwargs": {"action_mode": "paper"}}
    args = JaxTrainArgs(env_id="WedgeTurn-v2", out=tmp_path,
                        hyperparams=json.dumps({"finetune": finetune}))  # fmt: skip
    with pytest.raises(UserError, match=r"action_space is \(3,\), the first's \(5,\)"):
        main(args)
    assert not any(tmp_path.iterdir())
