"""Soft Actor-Critic (Haarnoja et al. 2018) in PyTorch: twin Q critics with target networks, a tanh-squashed
Gaussian actor, automatic temperature with target entropy ``-|A|``, Adam.

:meth:`SAC.update` is the whole algorithm, top to bottom, on one sampled batch; the small functions above it
are its loss pieces. :meth:`SAC.learn` collects with a :class:`Collector` (one ``gymnasium.Env`` or a
``VectorEnv``) and trains ``replay_ratio`` updates per env step. ``predict``, ``save`` and ``load`` follow
Stable-Baselines3.

Speed without hiding the maths: the three losses share one backward pass and one fused Adam step, the
critics' weight gradients are not computed for the actor loss, the replay buffer hands out torch tensors, the
target networks move by one fused ``lerp``, and loss values only become Python numbers when they are logged.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv

from drlplan.errors import InputError
from drlplan.rl.buffers import Batch, ReplayBuffer
from drlplan.rl.networks import Actor, TwinQ

# ----------------------------------------------------------------------------- loss pieces


def soft_q_target(rewards: torch.Tensor, discounts: torch.Tensor, next_q: torch.Tensor,
                  next_log_prob: torch.Tensor, alpha: torch.Tensor | float) -> torch.Tensor:
    """``r + discount * (min(Q1', Q2') - alpha * log pi(a'|s'))``; ``next_q`` is ``(2, B)``."""
    return rewards + discounts * (next_q.min(dim=0).values - alpha * next_log_prob)


def critic_losses(q: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean squared error of each critic ``(2, B)`` against the target ``(B,)``: ``(qf1_loss, qf2_loss)``."""
    return ((q - target) ** 2).mean(dim=1)


def actor_loss(log_prob: torch.Tensor, q_pi: torch.Tensor, alpha: torch.Tensor | float) -> torch.Tensor:
    """``mean(alpha * log pi(a|s) - min(Q1, Q2)(s, a))`` for reparameterised ``a ~ pi``; ``q_pi`` is ``(2, B)``."""
    return (alpha * log_prob - q_pi.min(dim=0).values).mean()


def alpha_loss(log_alpha: torch.Tensor, log_prob: torch.Tensor, target_entropy: float) -> torch.Tensor:
    """Temperature loss ``-mean(log_alpha * (log pi + target_entropy))``: raises alpha while the policy's
    entropy is below the target."""
    return -(log_alpha * (log_prob.detach() + target_entropy)).mean()


# ----------------------------------------------------------------------------- collection


def env_spaces(env: gym.Env | VectorEnv) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The single observation and action spaces of an env or a vector env."""
    if isinstance(env, VectorEnv):
        return env.single_observation_space, env.single_action_space
    return env.observation_space, env.action_space


def check_autoreset(env: gym.Env | VectorEnv) -> None:
    """Refuse a vector env that does not autoreset on the next step (Gymnasium's default mode), the only one
    the replay buffer reads correctly: in the others a final observation and the next reset would be stored
    as one transition."""
    if isinstance(env, VectorEnv):
        mode = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.NEXT_STEP.value):
            raise InputError(f"SAC needs a vector env in autoreset mode NEXT_STEP, got {mode}")


class Collector:
    """Steps an env (or a vector env) with an actor and feeds a replay buffer; tracks finished episodes.

    Actions in the buffer are the actor's, in ``[-1, 1]``; the env gets them scaled to its action bounds.
    ``on_restart(idx, obs)`` may change the tasks of envs ``idx`` that just started a new episode (it returns
    their observations), as PSAC's task reversal does.
    """

    def __init__(self, env: gym.Env | VectorEnv, buffer: ReplayBuffer, actor: Actor, seed: int | None = None,
                 on_restart: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None):
        self.env, self.buffer, self.actor, self.on_restart = env, buffer, actor, on_restart
        self.vector = isinstance(env, VectorEnv)
        self.num_envs = env.num_envs if self.vector else 1
        _, act_space = env_spaces(env)
        self._low, self._high = act_space.low.astype(np.float64), act_space.high.astype(np.float64)
        self.rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        self.obs = np.asarray(obs, np.float32).reshape(self.num_envs, -1)
        self._restarting = np.zeros(self.num_envs, dtype=bool)
        self._return = np.zeros(self.num_envs)
        self._length = np.zeros(self.num_envs, dtype=np.int64)
        self.steps = 0
        self.episodes: list[dict[str, float]] = []  # finished since the last drain()

    def act(self, random: bool) -> np.ndarray:
        """Actions ``(num_envs, act_dim)`` in ``[-1, 1]``: uniform, or drawn from the actor."""
        if random:
            return self.rng.uniform(-1.0, 1.0, (self.num_envs, self._low.size)).astype(np.float32)
        with torch.inference_mode():
            return self.actor.act(torch.from_numpy(self.obs)).numpy()

    def step(self, random: bool = False) -> int:
        """One step of every env; returns the number of env steps taken."""
        actions = self.act(random)
        scaled = self._low + (actions.astype(np.float64) + 1.0) * 0.5 * (self._high - self._low)
        if self.vector:
            next_obs, rewards, terminated, truncated, infos = self.env.step(scaled)
        else:
            next_obs, rewards, terminated, truncated, infos = self.env.step(scaled[0])
            next_obs, rewards = np.asarray(next_obs, np.float32)[None], np.array([rewards], dtype=np.float64)
            terminated, truncated = np.array([terminated]), np.array([truncated])
        self.buffer.add(self.obs, actions, rewards, next_obs, terminated, truncated)
        next_obs = np.array(next_obs, dtype=np.float32)
        ended = terminated | truncated
        self._return += rewards
        self._length += ~self._restarting
        for i in np.flatnonzero(ended):
            success = infos.get("is_success")
            self.episodes.append({"return": float(self._return[i]), "length": int(self._length[i]),
                                  "success": float(np.asarray(success).reshape(-1)[i]) if success is not None
                                  else math.nan})
        self._return[ended] = 0.0
        self._length[ended] = 0
        if self.vector:
            restarted = np.flatnonzero(self._restarting)
            if self.on_restart is not None and restarted.size:
                next_obs[restarted] = self.on_restart(restarted, next_obs[restarted])
            self._restarting = ended
        elif ended[0]:
            next_obs = np.asarray(self.env.reset()[0], np.float32)[None]
        self.obs = next_obs
        self.steps += self.num_envs
        return self.num_envs

    def drain(self) -> list[dict[str, float]]:
        """The episodes finished since the last call (return, length, success)."""
        out, self.episodes = self.episodes, []
        return out


# ----------------------------------------------------------------------------- the algorithm


class SAC:
    """Soft Actor-Critic for a ``Box`` action space (see the module docstring).

    ``env`` gives the spaces (and is what :meth:`learn` trains on); every hyperparameter is a keyword with
    the SB3/CleanRL default. ``replay_ratio`` is gradient updates per env step; ``ent_coef`` is ``"auto"``
    (learned, starting at ``init_alpha``) or a fixed number; ``target_entropy`` defaults to ``-|A|``.
    ``actor_averaging > 0`` also keeps a Polyak average of the actor's weights (``theta_avg <- theta_avg +
    actor_averaging * (theta - theta_avg)`` after every update), which smooths out the update-to-update
    jitter of the policy; :attr:`eval_actor` (used by :meth:`predict`) is then that average, while collection
    keeps using the current actor.

    On a CPU, call ``torch.set_flush_denormal(True)`` before training (``drlplan train`` does): denormal
    floats slow the arithmetic, by about an eighth of each step on Pendulum-v1.
    """

    def __init__(self, env: gym.Env | VectorEnv, *, learning_rate: float = 3e-4, buffer_size: int = 1_000_000,
                 learning_starts: int = 100, batch_size: int = 256, tau: float = 0.005, gamma: float = 0.99,
                 replay_ratio: float = 1.0, n_step: int = 1, hidden: Sequence[int] = (256, 256),
                 ent_coef: str | float = "auto", init_alpha: float = 1.0, target_entropy: float | None = None,
                 actor_averaging: float = 0.0, seed: int | None = None):
        check_autoreset(env)
        obs_space, act_space = env_spaces(env)
        self.env = env
        self.obs_dim, self.act_dim = int(np.prod(obs_space.shape)), int(np.prod(act_space.shape))
        self.action_low, self.action_high = act_space.low.astype(np.float32), act_space.high.astype(np.float32)
        self.hparams = {"learning_rate": learning_rate, "buffer_size": buffer_size,
                        "learning_starts": learning_starts, "batch_size": batch_size, "tau": tau, "gamma": gamma,
                        "replay_ratio": replay_ratio, "n_step": n_step, "hidden": list(hidden),
                        "ent_coef": ent_coef, "init_alpha": init_alpha, "target_entropy": target_entropy,
                        "actor_averaging": actor_averaging}
        self.learning_starts, self.batch_size, self.tau, self.gamma = learning_starts, batch_size, tau, gamma
        self.replay_ratio, self.n_step = replay_ratio, n_step
        self.seed = seed
        if seed is not None:
            torch.manual_seed(seed)
        self.generator = torch.Generator().manual_seed(0 if seed is None else seed)
        self.actor = Actor(self.obs_dim, self.act_dim, hidden)
        self.critic = TwinQ(self.obs_dim, self.act_dim, hidden)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self._critic_params = list(self.critic.parameters())
        self._target_params = list(self.critic_target.parameters())
        self.actor_averaging = float(actor_averaging)
        self.actor_average = copy.deepcopy(self.actor).requires_grad_(False) if self.actor_averaging > 0 else None
        self._actor_params = list(self.actor.parameters())
        self._average_params = [] if self.actor_average is None else list(self.actor_average.parameters())
        self.autotune = ent_coef == "auto"
        self.target_entropy = -float(self.act_dim) if target_entropy is None else float(target_entropy)
        self.log_alpha = torch.tensor(math.log(init_alpha if self.autotune else float(ent_coef)),
                                      requires_grad=self.autotune)
        groups = [{"params": self._actor_params}, {"params": self._critic_params}]
        if self.autotune:
            groups.append({"params": [self.log_alpha]})
        self.optimizer = torch.optim.Adam(groups, lr=learning_rate, fused=True)
        num_envs = env.num_envs if isinstance(env, VectorEnv) else 1
        self.buffer = ReplayBuffer(buffer_size, self.obs_dim, self.act_dim, num_envs, n_step=n_step,
                                   gamma=gamma, next_step_autoreset=isinstance(env, VectorEnv))
        self.num_updates = 0
        self.num_timesteps = 0
        self._collector: Collector | None = None  # made by the first learn(), kept by the later ones

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One gradient step of the critics, the actor and the temperature on ``batch``; returns the losses
        (detached tensors, named as CleanRL logs them).

        The three losses are differentiated at the same parameters and applied in one Adam step, as in the
        SAC paper's algorithm (Stable-Baselines3 instead steps the critics before the actor loss).
        """
        alpha = self.log_alpha.detach().exp()

        # Critics: regress both Q(s, a) on the soft Bellman target built from the target networks.
        with torch.no_grad():
            next_actions, next_log_prob = self.actor.sample(batch.next_obs)
            next_q = self.critic_target(batch.next_obs, next_actions)
            target = soft_q_target(batch.rewards, batch.discounts, next_q, next_log_prob, alpha)
        q = self.critic(batch.obs, batch.actions)
        qf_losses = critic_losses(q, target)

        # Actor: maximise min Q + entropy through reparameterised actions; the critics' weights are held
        # fixed (their requires_grad is off while the graph of this forward pass is recorded).
        actions, log_prob = self.actor.sample(batch.obs)
        for p in self._critic_params:
            p.requires_grad_(False)
        q_pi = self.critic(batch.obs, actions)
        for p in self._critic_params:
            p.requires_grad_(True)
        pi_loss = actor_loss(log_prob, q_pi, alpha)
        loss = qf_losses.sum() + pi_loss

        # Temperature: move the policy's entropy toward the target entropy.
        if self.autotune:
            a_loss = alpha_loss(self.log_alpha, log_prob, self.target_entropy)
            loss = loss + a_loss
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()

        # Target networks: Polyak averaging, theta' <- theta' + tau * (theta - theta').
        with torch.no_grad():
            torch._foreach_lerp_(self._target_params, self._critic_params, self.tau)
            if self.actor_average is not None:
                torch._foreach_lerp_(self._average_params, self._actor_params, self.actor_averaging)
        self.num_updates += 1
        losses = {"losses/qf1_loss": qf_losses[0].detach(), "losses/qf2_loss": qf_losses[1].detach(),
                  "losses/qf1_values": q[0].detach().mean(), "losses/actor_loss": pi_loss.detach(),
                  "losses/alpha": alpha}
        if self.autotune:
            losses["losses/alpha_loss"] = a_loss.detach()
        return losses

    @property
    def eval_actor(self) -> Actor:
        """The actor to evaluate and deploy: the weight average if ``actor_averaging`` is on, else the actor."""
        return self.actor if self.actor_average is None else self.actor_average

    def train(self, gradient_steps: int) -> dict[str, torch.Tensor]:
        """``gradient_steps`` updates on batches sampled from the buffer; returns the last losses."""
        losses: dict[str, torch.Tensor] = {}
        for _ in range(gradient_steps):
            losses = self.update(self.buffer.sample(self.batch_size, self.generator))
        return losses

    def learn(self, total_timesteps: int, callback: Callable[[SAC, dict], bool | None] | None = None,
              log_interval: int = 1000) -> SAC:
        """Collect ``total_timesteps`` env steps on :attr:`env`, training as they come in.

        Every ``log_interval`` env steps ``callback(self, scalars)`` receives the latest losses and episode
        statistics; returning ``False`` stops training. A later call goes on with the same episodes.
        """
        if self._collector is None:
            self._collector = Collector(self.env, self.buffer, self.actor, self.seed)
        collector = self._collector
        due = 0.0
        next_log = self.num_timesteps + log_interval
        losses: dict[str, torch.Tensor] = {}
        episodes: list[dict[str, float]] = []
        end = self.num_timesteps + total_timesteps
        while self.num_timesteps < end:
            self.num_timesteps += collector.step(random=self.num_timesteps < self.learning_starts)
            if self.num_timesteps >= self.learning_starts and len(self.buffer):  # n-step rows come late
                due += self.replay_ratio * collector.num_envs
                steps, due = int(due), due - int(due)
                if steps:
                    losses = self.train(steps)
            if callback is not None and self.num_timesteps >= next_log:
                next_log += log_interval
                episodes += collector.drain()
                scalars = {k: float(v) for k, v in losses.items()}
                if episodes:
                    scalars["charts/episodic_return"] = float(np.mean([e["return"] for e in episodes]))
                    scalars["charts/episodic_length"] = float(np.mean([e["length"] for e in episodes]))
                    episodes = []
                if callback(self, scalars) is False:
                    break
        return self

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Actions for one observation or a batch, scaled to the env's bounds, and ``None``, as SB3's
        ``predict`` returns them; deterministic (the squashed mean) unless asked otherwise."""
        obs = torch.as_tensor(np.asarray(observation, np.float32))
        with torch.inference_mode():
            single = obs.ndim == 1
            obs = obs[None] if single else obs
            a = self.eval_actor.act(obs, deterministic)
        a = self.action_low + (a.numpy() + 1.0) * 0.5 * (self.action_high - self.action_low)
        return (a[0] if single else a), None

    # ------------------------------------------------------------------------- persistence
    def state_dict(self, include_buffer: bool = False) -> dict[str, Any]:
        """Networks, optimisers, temperature and counters (and the replay buffer if asked)."""
        state = {"hparams": self.hparams, "obs_dim": self.obs_dim, "act_dim": self.act_dim,
                 "action_low": self.action_low, "action_high": self.action_high,
                 "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                 "critic_target": self.critic_target.state_dict(), "log_alpha": self.log_alpha.detach().clone(),
                 "optimizer": self.optimizer.state_dict(),
                 "num_updates": self.num_updates, "num_timesteps": self.num_timesteps,
                 "generator": self.generator.get_state(), "torch_rng": torch.get_rng_state()}
        if self.actor_average is not None:
            state["actor_average"] = self.actor_average.state_dict()
        if include_buffer:
            state["buffer"] = self.buffer.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` into this (identically configured) instance."""
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.critic_target.load_state_dict(state["critic_target"])
        if self.actor_average is not None:
            self.actor_average.load_state_dict(state["actor_average"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.num_updates, self.num_timesteps = state["num_updates"], state["num_timesteps"]
        self.generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        if "buffer" in state:
            self.buffer.load_state_dict(state["buffer"])

    def save(self, path: str | Path, include_buffer: bool = False) -> Path:
        """Write a checkpoint atomically (see :mod:`drlplan.rl.checkpoint`)."""
        from drlplan.rl.checkpoint import save_checkpoint

        return save_checkpoint(self.state_dict(include_buffer), path)

    @classmethod
    def load(cls, path: str | Path, env: gym.Env | VectorEnv) -> SAC:
        """A SAC rebuilt from a checkpoint for ``env``; a missing or corrupt file raises an InputError."""
        from drlplan.rl.checkpoint import load_checkpoint

        state = load_checkpoint(path, required=("hparams", "actor", "critic"))
        obs_space, act_space = env_spaces(env)
        sizes = (int(np.prod(obs_space.shape)), int(np.prod(act_space.shape)))
        if sizes != (state.get("obs_dim"), state.get("act_dim")):
            raise InputError(f"checkpoint {path}: made for observations of {state.get('obs_dim')} and actions of "
                             f"{state.get('act_dim')} values, but the env has {sizes[0]} and {sizes[1]}")
        model = cls(env, **state["hparams"])
        model.load_state_dict(state)
        return model
