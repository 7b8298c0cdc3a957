"""A policy trained with rejax (``python -m wedge_env.training.jax_train``) as plain arrays.

rejax's actors are a multilayer perceptron (``rejax.networks.MLP``: Dense then the activation,
per hidden layer) with an ``action_mean`` head: PPO's ``GaussianPolicy`` (a state-free
``action_log_std``; the action is clipped into the action space) and SAC's
``SquashedGaussianPolicy`` (a second Dense head ``action_log_std``, clipped to (−10, 2); the
action is ``loc + scale · tanh(·)``).  :func:`export_policy` writes those weights, the
activation and rejax's running observation statistics to ``policy.npz``;
:class:`MLPPolicy` runs them with NumPy, so that a loaded run needs neither JAX nor pickle
(``np.load(..., allow_pickle=False)``).  :func:`wedge_env.agents.run.load_run` returns such
a run as a :class:`~wedge_env.agents.run.RunPolicy` whose ``predict`` normalises the
observation as rejax did during training (``(obs − mean) / sqrt(var + 1e−8)``,
:class:`ObsStats`) before the network.
"""

from __future__ import annotations

import io
import itertools
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

POLICY = "policy.npz"
FORMAT = "rejax-policy-1"
HEADS = ("gaussian", "squashed")  # PPO's GaussianPolicy, SAC's SquashedGaussianPolicy
#: rejax's ``agent_kwargs["activation"]`` names (``flax.linen`` functions) in NumPy.
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "swish": lambda x: x / (1.0 + np.exp(-x)),
    "silu": lambda x: x / (1.0 + np.exp(-x)),
    "relu": lambda x: np.maximum(x, 0.0),
    "tanh": np.tanh,
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
}
#: rejax's SAC clips the log standard deviation head to this range.
SAC_LOG_STD_RANGE = (-10.0, 2.0)
#: rejax's ``normalize_obs``: ``(x - mean) / sqrt(var + RMS_EPSILON)``.
RMS_EPSILON = 1e-8


class ObsStats:
    """rejax's frozen running observation statistics (``RMSState``), as SB3's VecNormalize
    ``normalize_obs`` that :class:`~wedge_env.agents.run.RunPolicy` calls."""

    def __init__(self, mean: np.ndarray, var: np.ndarray) -> None:
        self.mean, self.var = np.asarray(mean, np.float64), np.asarray(var, np.float64)

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        return (np.asarray(obs, np.float64) - self.mean) / np.sqrt(self.var + RMS_EPSILON)


class MLPPolicy:
    """rejax's actor network in NumPy, with SB3's ``predict`` (observations already
    normalised).  ``layers``: (kernel, bias) of each hidden layer then of ``action_mean``;
    ``log_std``: PPO's vector or SAC's head (kernel, bias)."""

    def __init__(
        self,
        layers: list[tuple[np.ndarray, np.ndarray]],
        log_std: Any,
        activation: str,
        head: str,
        low: np.ndarray,
        high: np.ndarray,
    ) -> None:
        if activation not in ACTIVATIONS or head not in HEADS:
            raise ValueError(f"activation {activation!r} or head {head!r} is not supported")
        self.layers, self.log_std, self.activation, self.head = layers, log_std, activation, head
        self.low, self.high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        self.rng = np.random.default_rng()

    @property
    def sizes(self) -> tuple[int, int]:
        """(observation size, action size) of the network."""
        return self.layers[0][0].shape[0], self.layers[-1][1].shape[0]

    def features(self, obs: np.ndarray) -> np.ndarray:
        x, act = np.asarray(obs, np.float64), ACTIVATIONS[self.activation]
        for kernel, bias in self.layers[:-1]:
            x = act(x @ kernel + bias)
        return x

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        obs = np.asarray(observation)
        batch = obs.reshape(-1, obs.shape[-1])
        h = self.features(batch)
        kernel, bias = self.layers[-1]
        mean = h @ kernel + bias
        if self.head == "gaussian":  # GaussianPolicy.act: a sample clipped into the space
            std = np.exp(self.log_std)
            u = mean if deterministic else mean + std * self.rng.standard_normal(mean.shape)
            action = np.clip(u, self.low, self.high)
        else:  # SquashedGaussianPolicy: loc + scale * tanh(sample)
            log_std = np.clip(h @ self.log_std[0] + self.log_std[1], *SAC_LOG_STD_RANGE)
            u = (
                mean
                if deterministic
                else mean + np.exp(log_std) * self.rng.standard_normal(mean.shape)
            )
            loc, scale = (self.high + self.low) / 2, (self.high - self.low) / 2
            action = loc + scale * np.tanh(u)
        action = action.astype(np.float32)
        return (action[0] if obs.ndim == 1 else action), None


def _dense(node: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(node["kernel"], np.float32), np.asarray(node["bias"], np.float32)


def export_policy(
    algo: str, actor_params: Any, obs_rms: Any, activation: str, low: Any, high: Any
) -> bytes:
    """``policy.npz`` of a rejax actor: ``actor_params`` is ``ts.actor_ts.params`` (flax's
    ``{"params": {"features": {"Dense_i": ...}, "action_mean": ..., "action_log_std": ...}}``),
    ``obs_rms`` ``ts.obs_rms_state`` or None (no normalisation)."""
    p = actor_params["params"]
    hidden = sorted(p["features"], key=lambda name: int(name.rsplit("_", 1)[1]))
    layers = [_dense(p["features"][name]) for name in hidden] + [_dense(p["action_mean"])]
    fields: dict[str, Any] = {
        "format": np.array(FORMAT),
        "activation": np.array(activation),
        "head": np.array("gaussian" if algo == "ppo" else "squashed"),
        "low": np.asarray(low, np.float32),
        "high": np.asarray(high, np.float32),
        "n_layers": np.array(len(layers)),
    }
    for i, (kernel, bias) in enumerate(layers):
        fields[f"kernel_{i}"], fields[f"bias_{i}"] = kernel, bias
    if algo == "ppo":
        fields["log_std"] = np.asarray(p["action_log_std"], np.float32)
    else:
        fields["log_std_kernel"], fields["log_std_bias"] = _dense(p["action_log_std"])
    if obs_rms is not None:
        fields["obs_mean"] = np.asarray(obs_rms.mean, np.float32)
        fields["obs_var"] = np.asarray(obs_rms.var, np.float32)
    buffer = io.BytesIO()
    np.savez(buffer, **fields)
    return buffer.getvalue()


def policy_from_npz(data: bytes, where: Path) -> tuple[MLPPolicy, ObsStats | None]:
    """The policy and observation statistics of :func:`export_policy`'s ``data`` (ValueError
    naming ``where`` for a file that is not one)."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            f = {key: npz[key] for key in npz.files}
        if str(f["format"]) != FORMAT:
            raise ValueError(f"format {f['format']!s}, not {FORMAT}")
        n = int(f["n_layers"])
        layers = [(f[f"kernel_{i}"], f[f"bias_{i}"]) for i in range(n)]
        for (k0, _), (k1, b1) in itertools.pairwise(layers):
            if k0.shape[1] != k1.shape[0] or b1.shape != (k1.shape[1],):
                raise ValueError("the layers' shapes do not chain")
        head = str(f["head"])
        log_std = f["log_std"] if head == "gaussian" else (f["log_std_kernel"], f["log_std_bias"])
        policy = MLPPolicy(layers, log_std, str(f["activation"]), head, f["low"], f["high"])
        stats = ObsStats(f["obs_mean"], f["obs_var"]) if "obs_mean" in f else None
    except (OSError, KeyError, ValueError, TypeError, IndexError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{where}: not a rejax policy ({exc})") from None
    return policy, stats


__all__ = ["POLICY", "MLPPolicy", "ObsStats", "export_policy", "policy_from_npz"]
