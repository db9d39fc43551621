"""The networks of SAC: a tanh-squashed Gaussian actor and twin Q critics (``torch.nn.Linear`` layers with
their default initialisation).

The two critics are two plain MLPs rather than one batched ensemble: on CPU, ``torch.bmm`` over stacked
weights measured slower than two ``addmm`` calls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn
from torch.nn import functional as F

#: Bounds of the actor's log standard deviation (CleanRL's values), reached smoothly through a tanh.
LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


def mlp(sizes: Sequence[int]) -> nn.Sequential:
    """Linear layers of the given sizes with ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for k in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[k], sizes[k + 1]))
        if k < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


def tanh_gaussian_log_prob(u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Log density of ``tanh(u)`` for ``u ~ N(mean, exp(log_std))``, summed over the last axis.

    ``log N(u) - sum log(1 - tanh(u)^2)``, with ``log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u))`` (exact
    and stable where ``tanh(u)`` rounds to +-1).
    """
    normal = -0.5 * ((u - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    log_det = 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))
    return (normal - log_det).sum(-1)


class Actor(nn.Module):
    """``obs -> (mean, log_std)`` of a Gaussian over pre-squash actions; actions are ``tanh`` of a draw,
    in ``[-1, 1]``."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int] = (256, 256)):
        super().__init__()
        self.obs_dim, self.act_dim, self.hidden = int(obs_dim), int(act_dim), tuple(int(h) for h in hidden)
        self.trunk = mlp([self.obs_dim, *self.hidden])
        self.head = nn.Linear(self.hidden[-1] if self.hidden else self.obs_dim, 2 * self.act_dim)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = F.relu(self.trunk(obs), inplace=True) if self.hidden else obs
        mean, raw = self.head(h).chunk(2, dim=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(raw) + 1.0)
        return mean, log_std

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action draw and its log probability ``(B,)``."""
        mean, log_std = self(obs)
        u = mean + log_std.exp() * torch.randn_like(mean)
        return torch.tanh(u), tanh_gaussian_log_prob(u, mean, log_std)

    def act(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        """An action without its log probability (for collection); ``deterministic``: the squashed mean, the
        action used for evaluation and deployment."""
        mean, log_std = self(obs)
        return torch.tanh(mean if deterministic else mean + log_std.exp() * torch.randn_like(mean))


class TwinQ(nn.Module):
    """Two independent Q networks ``(obs, action) -> Q``; :meth:`forward` returns both, shape ``(2, B)``."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int] = (256, 256)):
        super().__init__()
        sizes = [int(obs_dim) + int(act_dim), *(int(h) for h in hidden), 1]
        self.q1, self.q2 = mlp(sizes), mlp(sizes)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, action], dim=-1)
        return torch.stack([self.q1(x).squeeze(-1), self.q2(x).squeeze(-1)])
