"""A vector env for few cores: env 0 steps in this process while the others step in workers.

gymnasium's ``AsyncVectorEnv`` keeps every env in a worker and its main process waits for them:
on two cores its two envs gave 0.94x the steps per second of one env in-process (docs/envs.md),
because the main process idles through every step and then works in series (pipes, copies,
info merging) while the workers wait. Here the main process flies env 0 itself between sending
the workers their actions and collecting their results, so on two cores two envs use both.

Made with ``gymnasium.make_vec("cgsim/Navigate-v0", num_envs=N,
vectorization_mode="vector_entry_point", **env_kwargs)``, or directly. Autoreset is gymnasium's
``NEXT_STEP`` mode (an env that ended is reset by the next ``step``, whose action it ignores), as
in gymnasium's own vector envs; seeds, spaces and infos are theirs too.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import time
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from cgsim.errors import CgsimError, ConfigError

SPIN_S = 0.002
"""A worker polls for its next command this long before it blocks, and the main process for a
worker's reply: steps come back to back, and a blocked process woken by the pipe costs more than
the poll (measured on shared 2-vCPU hosts; the main process's poll gave 1.06x the vector env's
steps per second, paired over 14 runs in turn)."""


class _Stepper:
    """One env with NEXT_STEP autoreset: the step after an episode ended resets it."""

    def __init__(self, env_kwargs: dict[str, Any]):
        from cgsim.envs.navigate import NavigateEnv

        self.env = NavigateEnv(**env_kwargs)
        self.ended = False

    def reset(self, seed: int | None, options: dict | None) -> tuple[Any, dict]:
        self.ended = False
        return self.env.reset(seed=seed, options=options)

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict]:
        if self.ended:
            obs, info = self.reset(None, None)
            return obs, 0.0, False, False, info
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.ended = bool(terminated or truncated)
        return obs, float(reward), bool(terminated), bool(truncated), info


class _SharedObs:
    """An observation (the env's ``Dict`` of ``Box`` spaces) laid out in one shared byte buffer:
    a worker writes its env's observation there and the main process copies it straight into the
    batch, so the grids are never pickled."""

    def __init__(self, space: gym.Space, buffer: Any = None):
        assert isinstance(space, gym.spaces.Dict)  # cgsim.envs.spaces builds a Dict of Boxes
        self.fields: list[tuple[str, int, tuple[int, ...], np.dtype]] = []
        offset = 0
        for key, leaf in space.spaces.items():
            assert isinstance(leaf, gym.spaces.Box), key
            offset = -(-offset // 8) * 8  # 8-byte aligned
            self.fields.append((key, offset, leaf.shape, np.dtype(leaf.dtype)))
            offset += int(np.prod(leaf.shape)) * np.dtype(leaf.dtype).itemsize
        self.nbytes = offset
        self.views: dict[str, np.ndarray] = {}
        if buffer is not None:
            raw = np.frombuffer(buffer, dtype=np.uint8, count=self.nbytes)
            self.views = {
                key: raw[offset : offset + int(np.prod(shape)) * dtype.itemsize]
                .view(dtype)
                .reshape(shape)
                for key, offset, shape, dtype in self.fields
            }

    def write(self, obs: dict[str, np.ndarray]) -> None:
        for key, view in self.views.items():
            view[...] = obs[key]


def _worker(conn: Connection, env_kwargs: dict[str, Any], buffer: Any) -> None:
    """Serve one env: a mistake in a command is sent back (the env stays), EOF ends it.

    A step's action comes as its raw float32 bytes, every other command pickled; the observation
    is written to the shared ``buffer`` and the reply carries None in its place."""
    stepper = None
    try:
        stepper = _Stepper(env_kwargs)
        env = stepper.env
        shared = _SharedObs(env.observation_space, buffer)
        action_shape = env.action_space.shape or ()
        conn.send(("ok", None))
    except Exception as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        conn.close()
        return

    def reply(result: tuple) -> tuple:
        shared.write(result[0])
        return (None, *result[1:])

    try:
        while True:
            deadline = time.perf_counter() + SPIN_S
            while not conn.poll(0) and time.perf_counter() < deadline:
                pass
            message = conn.recv_bytes()
            try:
                if message[:1] == _STEP:
                    action = np.frombuffer(message, np.float32, offset=1)
                    if action.size == int(np.prod(action_shape)):  # else the env names it
                        action = action.reshape(action_shape)
                    answer: Any = reply(stepper.step(action))
                else:
                    command, data = pickle.loads(message)
                    if command == "close":
                        break
                    if command != "reset":
                        raise CgsimError(f"unknown command {command!r}")
                    answer = reply(stepper.reset(*data))
            except Exception as exc:  # the main process raises it, naming the env
                said = str(exc) if isinstance(exc, CgsimError) else f"{type(exc).__name__}: {exc}"
                conn.send(("error", said))
                continue
            conn.send(("ok", answer))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        stepper.env.close()
        conn.close()


_STEP = b"s"
"""First byte of a step command (the action's float32 bytes follow); other commands are pickled
(a pickle never starts with it)."""


class NavigateVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` navigation envs (the same keyword arguments each): env 0 in this process,
    envs 1..N-1 in worker processes (one each)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 2, context: str | None = None, **env_kwargs: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.num_envs = num_envs
        self._local = _Stepper(env_kwargs)
        env = self._local.env
        self._shared: list[_SharedObs] = []
        ctx: Any = mp.get_context(context)
        self._conns: list[Connection] = []
        self._processes: list[Any] = []
        self._layout = _SharedObs(env.observation_space)
        for _ in range(num_envs - 1):
            buffer = ctx.RawArray("B", self._layout.nbytes)
            self._shared.append(_SharedObs(env.observation_space, buffer))
            parent, child = ctx.Pipe()
            process = ctx.Process(target=_worker, args=(child, env_kwargs, buffer), daemon=True)
            process.start()
            child.close()
            self._conns.append(parent)
            self._processes.append(process)
        self._closed = False
        self._collect()
        self.single_observation_space = env.observation_space
        self.single_action_space = env.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = env.render_mode
        self.spec = env.spec

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ConfigError(f"reset: {len(seeds)} seeds for {self.num_envs} envs")
        for i, conn in enumerate(self._conns, start=1):
            conn.send_bytes(pickle.dumps(("reset", (seeds[i], options))))
        try:
            results = [self._local.reset(seeds[0], options)]
        finally:
            replies = self._collect()
        results += replies
        infos: dict[str, Any] = {}
        for i, (_, info) in enumerate(results):
            infos = self._add_info(infos, info, i)
        return self._batch([o for o, _ in results]), infos

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict]:
        try:
            actions = np.asarray(actions, dtype=np.float32)  # the workers read float32 bytes
        except (TypeError, ValueError):
            raise ConfigError(f"step: actions must be numbers, got {actions!r}") from None
        if actions.ndim == 0 or actions.shape[0] != self.num_envs:
            raise ConfigError(
                f"step: actions must hold one action per env ({self.num_envs}), got shape "
                f"{actions.shape}"
            )
        for i, conn in enumerate(self._conns, start=1):
            conn.send_bytes(_STEP + actions[i].tobytes())
        try:
            results = [self._local.step(actions[0])]  # while the workers fly theirs
            infos = self._add_info({}, results[0][4], 0)
            batch = self._begin_batch(results[0][0])  # env 0's part while the workers finish
        finally:  # a mistake in env 0 still collects the workers' replies (pipes stay in step)
            replies = self._collect()
        results += replies
        for i, result in enumerate(replies, start=1):
            infos = self._add_info(infos, result[4], i)
        obs = self._end_batch(batch)
        rewards = np.array([r[1] for r in results], dtype=np.float64)
        terminated = np.array([r[2] for r in results], dtype=np.bool_)
        truncated = np.array([r[3] for r in results], dtype=np.bool_)
        return obs, rewards, terminated, truncated, infos

    def _batch(self, observations: list[Any]) -> dict[str, np.ndarray]:
        """The envs' observations as one fresh batch (callers may keep it)."""
        return self._end_batch(self._begin_batch(observations[0]))

    def _begin_batch(self, first: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Fresh batch arrays holding env 0's observation."""
        batch = {}
        for key, _, shape, dtype in self._layout.fields:
            batch[key] = np.empty((self.num_envs, *shape), dtype)
            batch[key][0] = first[key]
        return batch

    def _end_batch(self, batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``batch`` completed from the workers' shared buffers."""
        for i, shared in enumerate(self._shared, start=1):
            for key, view in shared.views.items():
                batch[key][i] = view
        return batch

    def _collect(self) -> list[Any]:
        """Every worker's reply to the last command; then the first mistake among them, raised
        naming its env (after all replies are in, so the next command finds the pipes clear)."""
        replies: list[Any] = []
        errors: list[str] = []
        for i, conn in enumerate(self._conns, start=1):
            deadline = time.perf_counter() + SPIN_S
            while not conn.poll(0) and time.perf_counter() < deadline:
                pass
            try:
                status, payload = conn.recv()
            except EOFError:
                self.close()
                raise CgsimError(f"NavigateVectorEnv: the worker of env {i} died") from None
            replies.append(payload)
            if status == "error":
                errors.append(f"env {i}: {payload}")
        if errors:
            raise CgsimError(f"NavigateVectorEnv: {'; '.join(errors)}")
        return replies

    def close_extras(self, **kwargs: Any) -> None:
        if self._closed:
            return
        self._closed = True
        for conn in self._conns:
            try:
                conn.send_bytes(pickle.dumps(("close", None)))
            except (BrokenPipeError, OSError):
                pass
        for process in self._processes:
            process.join(timeout=5)
            if process.is_alive():
                process.terminate()
        for conn in self._conns:
            conn.close()
        self._local.env.close()
