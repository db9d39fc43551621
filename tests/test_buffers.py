"""The replay buffer: n-step returns, timeouts (bootstrap) against terminations (none), next-step autoreset."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drlplan.rl.buffers import ReplayBuffer

GAMMA = 0.9


def rows(buf: ReplayBuffer) -> list[tuple]:
    """Stored transitions as sorted tuples (obs[0], action[0], reward, next_obs[0], discount)."""
    n = len(buf)
    out = zip(buf.obs[:n, 0].tolist(), buf.actions[:n, 0].tolist(), buf.rewards[:n].tolist(),
              buf.next_obs[:n, 0].tolist(), buf.discounts[:n].tolist())
    return sorted(tuple(round(v, 4) for v in r) for r in out)


def add(buf, obs, rew, next_obs, term=False, trunc=False):
    buf.add(np.array([[obs]]), np.array([[obs]]), np.array([rew]), np.array([[next_obs]]), np.array([term]),
            np.array([trunc]))


def test_one_step_discounts_timeout_termination_and_plain_steps():
    buf = ReplayBuffer(10, 1, 1, gamma=GAMMA, next_step_autoreset=False)
    add(buf, 0.0, 1.0, 1.0)
    add(buf, 1.0, 2.0, 2.0, trunc=True)  # timeout: bootstrap from the final observation
    add(buf, 5.0, 3.0, 6.0, term=True)  # collision or goal: no bootstrap
    assert rows(buf) == [(0.0, 0.0, 1.0, 1.0, 0.9), (1.0, 1.0, 2.0, 2.0, 0.9), (5.0, 5.0, 3.0, 6.0, 0.0)]


@pytest.mark.parametrize("term, disc", [(True, (0.0, 0.0, 0.0)), (False, (0.729, 0.81, 0.9))])
def test_three_step_returns_by_hand(term, disc):
    buf = ReplayBuffer(10, 1, 1, n_step=3, gamma=GAMMA, next_step_autoreset=False)
    for t, r in enumerate([1.0, 2.0, 3.0]):
        add(buf, float(t), r, float(t + 1))
    # the first window is full: r0 + g r1 + g^2 r2, bootstrapped from obs 3 with g^3
    assert rows(buf) == [(0.0, 0.0, round(1 + 0.9 * 2 + 0.81 * 3, 4), 3.0, 0.729)]
    add(buf, 3.0, 4.0, 4.0, term=term, trunc=not term)
    assert rows(buf) == [(0.0, 0.0, 5.23, 3.0, 0.729),
                         (1.0, 1.0, round(2 + 0.9 * 3 + 0.81 * 4, 4), 4.0, disc[0]),
                         (2.0, 2.0, round(3 + 0.9 * 4, 4), 4.0, disc[1]),
                         (3.0, 3.0, 4.0, 4.0, disc[2])]


def test_next_step_autoreset_row_is_dropped():
    buf = ReplayBuffer(10, 1, 1, num_envs=2, gamma=GAMMA)
    step = lambda obs, nxt, term: buf.add(np.array(obs)[:, None], np.array(obs)[:, None], np.ones(2),
                                          np.array(nxt)[:, None], np.array(term), np.zeros(2, bool))
    step([0.0, 10.0], [1.0, 11.0], [True, False])  # env 0 ends
    step([1.0, 11.0], [50.0, 12.0], [False, False])  # env 0 only restarts: its row is dropped
    step([50.0, 12.0], [51.0, 13.0], [False, False])
    assert [r[0] for r in rows(buf)] == [0.0, 10.0, 11.0, 12.0, 50.0]


def reference(streams: list[list[tuple]], n: int) -> list[tuple]:
    """Brute-force n-step transitions of per-env step lists (obs, reward, next_obs, term, trunc), autoreset
    rows already removed."""
    out = []
    for steps in streams:
        episodes, cur = [], []
        for s in steps:
            cur.append(s)
            if s[3] or s[4]:
                episodes.append(cur)
                cur = []
        # an unfinished episode only yields the windows that are already full
        for ep, finished in [(e, True) for e in episodes] + [(cur, False)]:
            for t in range(len(ep)):
                window = ep[t:t + n]
                if len(window) < n and not finished:
                    continue
                ret = sum(GAMMA ** k * w[1] for k, w in enumerate(window))
                last = window[-1]
                disc = 0.0 if last[3] else GAMMA ** len(window)
                out.append(tuple(round(v, 4) for v in (ep[t][0], ep[t][0], ret, last[2], disc)))
    return sorted(out)


@pytest.mark.parametrize("n", [1, 3])
def test_random_vector_stream_matches_brute_force(n):
    rng = np.random.default_rng(n)
    envs, steps = 4, 60
    buf = ReplayBuffer(1000, 1, 1, num_envs=envs, n_step=n, gamma=GAMMA)
    streams: list[list[tuple]] = [[] for _ in range(envs)]
    restarting = np.zeros(envs, bool)
    for t in range(steps):
        obs = np.arange(envs) * 1000.0 + t
        rew = rng.normal(size=envs).round(2)
        term = rng.random(envs) < 0.1
        trunc = ~term & (rng.random(envs) < 0.1)
        buf.add(obs[:, None], obs[:, None], rew, obs[:, None] + 0.5, term, trunc)
        for i in np.flatnonzero(~restarting):
            streams[i].append((obs[i], rew[i], obs[i] + 0.5, term[i], trunc[i]))
        restarting = term | trunc
    assert rows(buf) == reference(streams, n)


def test_ring_overwrites_oldest_and_state_round_trip():
    buf = ReplayBuffer(3, 1, 1, gamma=GAMMA, next_step_autoreset=False)
    for t in range(5):
        add(buf, float(t), 0.0, float(t + 1))
    assert len(buf) == 3 and sorted(buf.obs[:, 0].tolist()) == [2.0, 3.0, 4.0]
    other = ReplayBuffer(3, 1, 1, gamma=GAMMA, next_step_autoreset=False)
    other.load_state_dict(buf.state_dict())
    assert rows(other) == rows(buf) and other.pos == buf.pos and other.added == 5
    batch = other.sample(8, torch.Generator().manual_seed(0))
    assert batch.obs.shape == (8, 1) and set(batch.obs[:, 0].tolist()) <= {2.0, 3.0, 4.0}
