"""Stable-Baselines3 callbacks of ``wedge_env.training.train``, its signal handling and the
atomic save of
a model folder.

Every file goes through :func:`wedge_env.training.report.atomic_write_bytes` (temporary
sibling, fsync, ``os.replace``, the umask's mode).  A model folder (:func:`save_model`) is
a run folder: config.yaml, the statistics (vecnormalize.npz), the replay buffer
(replay_buffer.npz), ``model.zip``, then the SHA256SUMS of them all, written last: a folder
whose SUMS hold is complete.  ``best/`` and each checkpoint are written into a staging
sibling and renamed into place (:func:`save_staged`), so that their files always belong
together.  No file is a pickle.  Importing this module imports SB3 and torch.
"""

from __future__ import annotations

import contextlib
import io
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from wedge_env.agents.run import (
    CHECKSUMS,
    CONFIG,
    MODEL,
    REPLAY_BUFFER,
    STATS,
    DecisionInterval,
    buffer_to_npz,
    checksums_text,
    stats_to_npz,
)
from wedge_env.task import TERMINATION_REASONS
from wedge_env.training.cli import Interrupted
from wedge_env.training.report import atomic_write_bytes, write_staged, write_text


def _saved(save: Callable[[io.BytesIO], None]) -> bytes:
    buffer = io.BytesIO()
    save(buffer)
    return buffer.getvalue()


def save_model(model: BaseAlgorithm, folder: Path, config_text: str,
               replay_buffer: bool = False, extra: Iterable[str] = ()) -> None:  # fmt: skip
    """Write ``model`` into the run folder ``folder``: config.yaml, vecnormalize.npz,
    replay_buffer.npz (``replay_buffer``), model.zip, then SHA256SUMS over them and the
    ``extra`` files of the folder that exist."""
    names = [CONFIG, MODEL]
    write_text(folder / CONFIG, config_text)
    stats = model.get_vec_normalize_env()
    if stats is not None:
        atomic_write_bytes(folder / STATS, stats_to_npz(stats))
        names.append(STATS)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        atomic_write_bytes(folder / REPLAY_BUFFER, buffer_to_npz(model.replay_buffer))
        names.append(REPLAY_BUFFER)
    atomic_write_bytes(folder / MODEL, _saved(model.save))
    names += [name for name in extra if (folder / name).is_file()]
    write_text(folder / CHECKSUMS, checksums_text(folder, names))


def save_staged(model: BaseAlgorithm, folder: Path, config_text: str,
                replay_buffer: bool = False) -> None:  # fmt: skip
    """:func:`save_model` into ``.NAME.PID.tmp`` beside ``folder``, then renamed to ``folder``
    (the previous one moved aside first, then removed): a reader finds the previous folder
    or the new one, each complete."""
    write_staged(folder, lambda staging: save_model(model, staging, config_text, replay_buffer))


class StopOnSignal(BaseCallback):
    """The SIGINT/SIGTERM handler, and the callback that ends ``learn`` on them.

    Before ``training`` is set a signal aborts the setup (:class:`Interrupted`).  From then on
    it is only recorded: ``on_step`` returns False, SB3 ends ``learn`` cleanly at the next env
    step, and further signals cannot interrupt the save that follows.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        super().__init__()
        self.signum: int | None = None
        self.training = False

    def __call__(self, signum: int, frame: Any) -> None:
        self.signum = self.signum or signum  # the first one is the reason
        if not self.training:
            raise Interrupted(signum)

    def _on_step(self) -> bool:
        return self.signum is None

    @contextlib.contextmanager
    def installed(self, handler: Any = None) -> Iterator[None]:
        """Inside the block the signals go to ``handler`` (default: this object).  Only the main
        thread can set handlers; elsewhere this does nothing."""
        main_thread = threading.current_thread() is threading.main_thread()
        handler = self if handler is None else handler
        previous = {s: signal.signal(s, handler) for s in self.SIGNALS if main_thread}
        try:
            yield
        finally:
            # After a signal (the setup aborted, or training stopped and saved) the rest of a
            # storm stays ignored until the exit: a second SIGINT in the exit path would
            # kill the process by SIGINT instead of its exit status 128 + the first signal.
            stopping = handler is self and self.signum is not None
            for s, old in previous.items():
                signal.signal(s, signal.SIG_IGN if stopping else old)

    @contextlib.contextmanager
    def ignored_by_children(self) -> Iterator[None]:
        """Processes started inside the block (SubprocVecEnv's workers and forkserver) inherit
        ignored signals, so a Ctrl-C to the process group stops only the trainer, which then
        closes them.  A signal that arrives meanwhile stays pending (blocked signals are never
        discarded on Linux) until the handler is back."""
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, self.SIGNALS)
        try:
            with self.installed(signal.SIG_IGN):
                yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


class SaveTo(BaseCallback):
    """Saves the model as the run folder ``folder`` (staged, :func:`save_staged`);
    EvalCallback's ``callback_on_new_best``."""

    def __init__(self, folder: Path, config_text: str) -> None:
        super().__init__()
        self.folder, self.config_text = folder, config_text

    def _on_step(self) -> bool:
        save_staged(self.model, self.folder, self.config_text)
        return True


class Checkpoints(BaseCallback):
    """Every ``every`` calls (env steps ÷ n_envs) a folder ``STEPS/`` with the run's config.yaml,
    the statistics, the replay buffer (``replay_buffer``) and the model: a run folder."""

    def __init__(self, folder: Path, every: int, config_text: str, replay_buffer: bool) -> None:
        super().__init__()
        self.folder, self.every = folder, every
        self.config_text, self.replay_buffer = config_text, replay_buffer

    def _on_step(self) -> bool:
        if self.n_calls % self.every == 0:
            target = self.folder / str(self.num_timesteps)
            save_staged(self.model, target, self.config_text, self.replay_buffer)
        return True


class Evaluation(EvalCallback):
    """SB3's EvalCallback with ``evaluations.npz`` written atomically to ``npz_path``, plus
    ``wall_s``: the seconds from the start of ``learn`` to the end of each evaluation, and
    ``eval_s``: the seconds each evaluation took (with the best model's save), so that a
    run's share of time in evaluation is ``eval_s.sum()`` over its training time; ``cpu_s``
    and ``eval_cpu_s``: the same in the process's CPU seconds (all threads).  Training's
    own seconds up to evaluation i are then ``wall_s[i] - eval_s[:i + 1].sum()``.

    Give it one eval env per episode (a VecEnv of ``n_eval_episodes`` envs): the episodes
    then run side by side, one batched ``predict`` per step.  With ``decision_interval``
    k > 1 the model acts every k-th step of the eval env and holds its action in between
    (:class:`wedge_env.agents.run.DecisionInterval`).  With ``stop_at`` training ends after
    the first evaluation whose mean return exceeds it (``reached_stop_at`` is then True);
    SB3's ``StopTrainingOnRewardThreshold`` stops at the best mean reaching it instead, and
    needs its parent wired through a ``CallbackList`` only since SB3 2.4."""

    def __init__(
        self,
        eval_env: Any,
        npz_path: Path,
        decision_interval: int = 1,
        stop_at: float | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(eval_env, **kwargs)
        self.npz_path = npz_path
        self.decision_interval = decision_interval
        self.stop_at = stop_at
        self.reached_stop_at = False
        self.wall_s: list[float] = []
        self.eval_s: list[float] = []
        self.cpu_s: list[float] = []
        self.eval_cpu_s: list[float] = []

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self.started, self.started_cpu = time.perf_counter(), time.process_time()

    def _on_step(self) -> bool:
        # The parent appends to its history and np.savez's it only when log_path is set:
        # give it a buffer in memory, then move the bytes into place atomically.
        self.log_path = buffer = io.BytesIO()  # type: ignore[assignment]
        model = self.model
        if self.decision_interval > 1:  # the parent evaluates self.model: act through k
            self.model = ActingEvery(model, self.decision_interval)  # type: ignore[assignment]
        start, start_cpu = time.perf_counter(), time.process_time()
        try:
            due = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0  # as the parent
            with evaluation_mode(model.policy, due):
                keep_going = super()._on_step()
        finally:
            self.model, self.log_path = model, None
        if buffer.tell():  # an evaluation ran and was written
            end, end_cpu = time.perf_counter(), time.process_time()
            self.wall_s.append(end - self.started)
            self.eval_s.append(end - start)
            self.cpu_s.append(end_cpu - self.started_cpu)
            self.eval_cpu_s.append(end_cpu - start_cpu)
            buffer.seek(0)
            history = dict(np.load(buffer))
            times = {
                k: np.array(getattr(self, k)) for k in ("wall_s", "eval_s", "cpu_s", "eval_cpu_s")
            }
            out = io.BytesIO()
            np.savez(out, **history, **times)
            atomic_write_bytes(self.npz_path, out.getvalue())
            if self.stop_at is not None and self.last_mean_reward > self.stop_at:
                self.reached_stop_at, keep_going = True, False
        return keep_going


@contextlib.contextmanager
def evaluation_mode(policy: Any, active: bool = True) -> Iterator[None]:
    """``policy`` in evaluation mode for a whole evaluation (``active``): SB3's ``predict``
    switches the policy to it on every call, walking every module (about 40 % of a
    batch-5 ``predict`` here); inside this block the switch is made once and each
    ``predict`` skips it.  The actions are those of ``predict``, bit for bit (a test);
    training switches the mode back itself (``policy.set_training_mode(True)``)."""
    if not active:
        yield
        return
    policy.set_training_mode(False)
    own = vars(policy).get("set_training_mode")  # an instance's own, e.g. an outer block's
    policy.set_training_mode = _keep_mode
    try:
        yield
    finally:
        if own is None:
            del policy.set_training_mode  # the class's method again
        else:
            policy.set_training_mode = own


def _keep_mode(mode: bool) -> None:
    """:func:`evaluation_mode`'s stand-in for ``set_training_mode``: the mode stays."""


class ActingEvery:
    """``model`` for EvalCallback, its ``predict`` through a :class:`DecisionInterval` of
    ``k`` steps; every other attribute is the model's."""

    def __init__(self, model: BaseAlgorithm, k: int) -> None:
        self.model = model
        self.predict = DecisionInterval(model, k).predict

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)


class Pruning(BaseCallback):
    """EvalCallback's ``callback_after_eval`` for an Optuna trial: reports each evaluation's
    mean return and ends training (``pruned``) when the trial's pruner says so."""

    def __init__(self, trial: Any) -> None:
        super().__init__()
        self.trial = trial
        self.evaluations: list[float] = []
        self.pruned = False

    def _on_step(self) -> bool:
        self.evaluations.append(float(self.parent.last_mean_reward))
        self.trial.report(self.evaluations[-1], len(self.evaluations) - 1)
        self.pruned = self.trial.should_prune()
        return not self.pruned


class EnvMetrics(BaseCallback):
    """TensorBoard scalars (``env/``) from the info of a WedgeTurn env.

    Per rollout: the mean per step of each ``reward_*`` component and the share of ``valid``
    steps.  Over the last ``window`` episodes: turns per episode and the share of each way an
    episode ended (a termination reason, or ``truncated``); over the last ``window`` turns:
    the median ``turn_dx``.  On the native vector env it reads the batched info arrays
    (``SB3VecEnvAdapter.batch_info``: no per-env dicts); on SB3's vector envs the per-env
    infos.
    """

    ENDS = (*TERMINATION_REASONS[1:], "truncated")

    def __init__(self, window: int = 100) -> None:
        super().__init__()
        self.episodes: deque[tuple[int, str]] = deque(maxlen=window)
        self.turn_dx: deque[float] = deque(maxlen=window)
        self.sums: dict[str, float] = {}
        self.steps = 0
        self.native: Any = None

    def _on_training_start(self) -> None:
        self.native = None  # found again: the model's env may have changed (set_env)

    @staticmethod
    def logged(key: str) -> bool:
        return key.startswith("reward_") or key == "valid"

    def _add(self, key: str, values: Any) -> None:
        if self.logged(key):
            self.sums[key] = self.sums.get(key, 0.0) + float(np.sum(values))

    def _on_step(self) -> bool:
        dones = np.asarray(self.locals["dones"], dtype=bool)
        infos = self.locals["infos"]
        if self.native is None:  # the innermost VecEnv, found once (wrappers forward slowly)
            env = getattr(self, "training_env", None)
            self.native = getattr(env, "unwrapped", env)
        batch = getattr(self.native, "batch_info", None)
        if batch is not None:  # the native env: this step's columns, finals where done
            live = ~dones  # a finished env's columns are its reset's; its step is in final_info
            for info, mask in ((batch, live), (batch.get("final_info", {}), True)):
                for key in [k for k in info if self.logged(k)]:
                    where = np.logical_and(info.get("_" + key, False), mask)  # no mask: none
                    total = self.sums.get(key, 0.0) + np.add.reduce(info[key], where=where)
                    self.sums[key] = float(total)
            if "turn_dx" in batch:
                self.turn_dx.extend(batch["turn_dx"][batch["_turn_dx"] & live].tolist())
            rows = [infos[i] for i in np.flatnonzero(dones)]
            self.steps += len(dones)
        else:
            rows = [info for info in infos if "turns_completed" in info]
            for info in rows:
                for key, value in info.items():
                    self._add(key, value)
            self.steps += len(rows)
        for info in rows:
            if "turn_dx" in info:
                self.turn_dx.append(info["turn_dx"])
        for info, done in zip(infos, dones, strict=True):
            if done and "turns_completed" in info:
                ended = info.get("termination_reason", "truncated")
                self.episodes.append((info["turns_completed"], ended))
        return True

    def _on_rollout_end(self) -> None:
        log = self.logger
        for key, total in self.sums.items() if self.steps else ():
            log.record_mean(
                "env/valid_share" if key == "valid" else f"env/{key}", total / self.steps
            )
        self.sums, self.steps = {}, 0
        if self.episodes:
            turns, ends = zip(*self.episodes, strict=True)
            log.record("env/turns_per_episode", float(np.mean(turns)))
            for end in self.ENDS:
                log.record(f"env/end_{end}", ends.count(end) / len(ends))
        if self.turn_dx:
            log.record("env/turn_dx_median", float(np.median(self.turn_dx)))
