"""PSAC, "bidirectional parallel SAC" (SPEC 1.3): SAC fed by the array simulator, with two switches.

* ``parallel``: a collector thread steps all robots of a :class:`~drlplan.rl.vector_env.NavVectorEnv` as one
  batch with its own CPU copy of the actor and pushes every transition into the shared replay buffer, while
  the learner (the calling thread) trains. The learner copies its actor weights to the collector every
  ``policy_sync_every`` updates, so the policy lag of collected data, counted in learner updates, is at most
  that number; it is logged as ``charts/policy_lag``. The two sides keep the configured replay ratio: the
  learner waits when it is ahead of ``replay_ratio * env_steps``, the collector when it is more than
  ``policy_sync_every`` updates ahead. Off, the same loop runs collection and learning in turn in one thread.
* ``bidirectional``: every task the simulator draws (map, start, goal) is also driven in reverse by the same
  robot in its next episode (:class:`TaskReverser`).

Torch ops and the simulator's compiled kernel do the heavy work of each side, so the two threads overlap on
two cores despite Python's GIL.
"""

from __future__ import annotations

import copy
import math
import threading
import time
from collections.abc import Callable

import numba
import numpy as np
import torch

from drlplan.rl.config import SimConfig
from drlplan.rl.sac import SAC, Collector
from drlplan.rl.vector_env import NavVectorEnv

#: Seconds a side sleeps while waiting for the other to catch up.
WAIT_S = 0.0005


class TaskReverser:
    """Runs every drawn task of a :class:`NavVectorEnv` a second time from goal to start.

    A car's reverse task starts at the goal pose turned around (heading + pi: it leaves the goal driving
    forward along the way it arrived), or at the goal pose itself where the turned footprint would collide
    (a tight bay: it must back out), and its goal is the original start position. Robots alternate: a drawn
    task, then its reverse, then the next draw. Use :meth:`on_restart` as the
    :class:`~drlplan.rl.sac.Collector`'s hook.
    """

    def __init__(self, env: NavVectorEnv):
        self.sim = env.sim
        n = self.sim.num_robots
        self.reversed = np.zeros(n, dtype=bool)  # the current episode is a reversed task
        self.start, self.goal = self.sim.start.copy(), self.sim.goal.copy()  # the current drawn tasks
        self.map_index = self.sim.map_index.copy()

    def on_restart(self, idx: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Robots ``idx`` just started a drawn episode: those whose finished one was drawn get its reverse
        instead. Returns the observations of ``idx``."""
        sim = self.sim
        rev = idx[~self.reversed[idx]]
        keep = idx[self.reversed[idx]]
        self.reversed[keep] = False
        self.start[keep], self.goal[keep], self.map_index[keep] = sim.start[keep], sim.goal[keep], \
            sim.map_index[keep]
        if rev.size:
            self.reversed[rev] = True
            start, goal = self.goal[rev].copy(), self.start[rev].copy()
            start[:, 2] += math.pi
            goal[:, 2] += math.pi
            start[:, 2] = np.angle(np.exp(1j * start[:, 2]))
            goal[:, 2] = np.angle(np.exp(1j * goal[:, 2]))
            sim.place(rev, start, goal, self.map_index[rev])
            blocked = rev[sim.collided[rev]]
            if blocked.size:
                sim.place(blocked, self.goal[blocked], goal[np.isin(rev, blocked)], self.map_index[blocked])
        return sim.obs[idx].copy()


class PSAC:
    """SAC on ``num_envs`` simulated robots with the ``parallel`` and ``bidirectional`` switches (see the
    module docstring); ``sac_kwargs`` go to :class:`~drlplan.rl.sac.SAC` (``replay_ratio`` is updates per
    env step, over all robots). Robot ``i`` draws its tasks from seed ``env_seed + i`` (default ``seed``)."""

    def __init__(self, sim_config: SimConfig, *, num_envs: int = 32, parallel: bool = True,
                 bidirectional: bool = True, policy_sync_every: int = 50, seed: int = 0,
                 env_seed: int | None = None, **sac_kwargs):
        self.env = NavVectorEnv(num_envs, sim_config)
        self.sac = SAC(self.env, seed=seed, **sac_kwargs)
        self.parallel, self.bidirectional, self.policy_sync_every = parallel, bidirectional, policy_sync_every
        self.actor = copy.deepcopy(self.sac.actor).requires_grad_(False) if parallel else self.sac.actor
        self.collector = Collector(self.env, self.sac.buffer, self.actor, seed if env_seed is None else env_seed)
        self.reverser = TaskReverser(self.env) if bidirectional else None
        self.collector.on_restart = self.reverser.on_restart if self.reverser else None
        self._weights_lock = threading.Lock()
        self._synced_at = 0  # learner update count of the collector's weights
        self._learn_from, self._updates_from = 0, 0  # learning (re)starts at this env step and update count
        self.lag_sum, self.lag_count = 0.0, 0

    @property
    def env_steps(self) -> int:
        return self.sac.num_timesteps

    def _updates_due(self) -> int:
        sac = self.sac
        if len(sac.buffer) < sac.batch_size:
            return 0
        start = max(sac.learning_starts, self._learn_from)
        return int(sac.replay_ratio * max(0, sac.num_timesteps - start)) - (sac.num_updates - self._updates_from)

    def _collect(self) -> None:
        random = self.sac.num_timesteps < self.sac.learning_starts
        with self._weights_lock:
            lag = self.sac.num_updates - self._synced_at if self.parallel else 0
            self.sac.num_timesteps += self.collector.step(random)
        self.lag_sum += lag
        self.lag_count += 1

    def _sync(self) -> None:
        with self._weights_lock, torch.no_grad():
            for dst, src in zip(self.actor.parameters(), self.sac.actor.parameters()):
                dst.copy_(src)
            self._synced_at = self.sac.num_updates

    def run(self, until_steps: int, on_update: Callable[[dict], None] | None = None,
            should_stop: Callable[[], bool] = lambda: False) -> None:
        """Collect and learn until :attr:`env_steps` reaches ``until_steps`` (or ``should_stop()``);
        ``on_update(losses)`` sees the losses of each update."""
        if not self.parallel:
            while self.env_steps < until_steps and not should_stop():
                self._collect()
                for _ in range(self._updates_due()):
                    losses = self.sac.train(1)
                    if on_update:
                        on_update(losses)
            return
        stop = threading.Event()
        numba_threads = numba.get_num_threads()  # numba's thread count is per thread: pass it on

        def collect() -> None:
            numba.set_num_threads(numba_threads)
            while self.env_steps < until_steps and not stop.is_set():
                if self._updates_due() > self.policy_sync_every:
                    time.sleep(WAIT_S)  # the learner is too far behind
                    continue
                self._collect()

        worker = threading.Thread(target=collect, name="psac-collector", daemon=True)
        worker.start()
        try:
            while worker.is_alive() and not should_stop():
                if self._updates_due() <= 0:
                    time.sleep(WAIT_S)
                    continue
                losses = self.sac.train(1)
                if on_update:
                    on_update(losses)
                if self.sac.num_updates - self._synced_at >= self.policy_sync_every:
                    self._sync()
        finally:
            stop.set()
            worker.join()
        self._sync()

    def take_lag(self) -> float:
        """Mean policy lag (learner updates) of the steps collected since the last call."""
        lag = self.lag_sum / self.lag_count if self.lag_count else 0.0
        self.lag_sum, self.lag_count = 0.0, 0
        return lag

    def state_dict(self, include_buffer: bool = False) -> dict:
        """The learner's state (see :meth:`SAC.state_dict`); the robots' episodes in progress are not kept."""
        return self.sac.state_dict(include_buffer)

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; the collector gets the restored actor. Without a stored replay buffer,
        learning pauses until the policy has collected ``learning_starts`` new env steps."""
        self.sac.load_state_dict(state)
        if "buffer" not in state:
            self._learn_from = self.sac.num_timesteps + self.sac.learning_starts
            self._updates_from = self.sac.num_updates
        self._sync()
