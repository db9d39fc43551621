"""SAC: the loss pieces against values computed by hand on tiny tensors, and the update's bookkeeping."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from drlplan.errors import InputError
from drlplan.rl.buffers import Batch
from drlplan.rl.networks import tanh_gaussian_log_prob
from drlplan.rl.sac import SAC, actor_loss, alpha_loss, critic_losses, soft_q_target

torch.set_num_threads(1)

R = torch.tensor([1.0, 2.0])
DISC = torch.tensor([0.99, 0.0])  # the second transition ended by a termination
NEXT_Q = torch.tensor([[3.0, 4.0], [5.0, 1.0]])  # (2 critics, 2 samples): min is [3, 1]
LOGP = torch.tensor([0.5, -1.0])


def test_soft_q_target_by_hand():
    # 1 + 0.99 * (min(3, 5) - 0.2 * 0.5) = 3.871; a termination keeps only the reward
    assert soft_q_target(R, DISC, NEXT_Q, LOGP, 0.2).tolist() == pytest.approx([3.871, 2.0])


def test_critic_losses_by_hand():
    q = torch.tensor([[1.0, 2.0], [3.0, 0.0]])
    # qf1: ((1-2)^2 + 0^2) / 2 = 0.5; qf2: ((3-2)^2 + (0-2)^2) / 2 = 2.5
    assert critic_losses(q, torch.tensor([2.0, 2.0])).tolist() == [0.5, 2.5]


def test_actor_loss_by_hand():
    # mean(0.2 * 0.5 - 3, 0.2 * -1 - 1) = mean(-2.9, -1.2)
    assert actor_loss(LOGP, NEXT_Q, 0.2).item() == pytest.approx(-2.05)


def test_alpha_loss_and_its_gradient_by_hand():
    log_alpha = torch.tensor(math.log(0.2), requires_grad=True)
    loss = alpha_loss(log_alpha, LOGP, target_entropy=-1.0)
    # -(log 0.2 * mean(0.5 - 1, -1 - 1)) = -(-1.6094379 * -1.25)
    assert loss.item() == pytest.approx(-2.0117974)
    loss.backward()
    # entropy 0.25 is above the target -1: the gradient 1.25 > 0 makes descent lower alpha
    assert log_alpha.grad.item() == pytest.approx(1.25)


def test_tanh_gaussian_log_prob_by_hand():
    u = torch.tensor([[0.0, 1.0]])
    mean = torch.tensor([[0.0, 0.5]])
    log_std = torch.tensor([[0.0, math.log(0.5)]])
    # dim 0: N(0; 0, 1) = -0.9189385, tanh'(0) = 1; dim 1: z = 1: -0.5 + log 2 - 0.9189385 = -0.7257913,
    # minus log(1 - tanh(1)^2) = log(0.4199743) = -0.8675613
    assert tanh_gaussian_log_prob(u, mean, log_std).item() == pytest.approx(-0.9189385 - 0.7257913 + 0.8675613)
    # saturated tanh stays finite
    assert torch.isfinite(tanh_gaussian_log_prob(torch.tensor([[40.0]]), torch.zeros(1, 1), torch.zeros(1, 1)))


def pendulum_model(**kwargs) -> SAC:
    return SAC(gym.make("Pendulum-v1"), hidden=(16, 16), buffer_size=500, batch_size=8, learning_starts=10,
               seed=0, **kwargs)


def random_batch(model: SAC, n: int = 8) -> Batch:
    g = torch.Generator().manual_seed(1)
    return Batch(torch.randn(n, model.obs_dim, generator=g), torch.rand(n, model.act_dim, generator=g) * 2 - 1,
                 torch.randn(n, generator=g), torch.randn(n, model.obs_dim, generator=g),
                 torch.tensor([0.99, 0.0] * (n // 2)))


def test_update_critic_gradient_is_the_critic_loss_alone_and_targets_move_by_tau():
    model = pendulum_model()
    batch = random_batch(model)
    before = pendulum_model()
    before.load_state_dict(model.state_dict())
    torch.manual_seed(5)
    model.update(batch)
    # Recompute the critic loss alone on the copy with the same noise: the actor loss must add nothing.
    torch.manual_seed(5)
    alpha = before.log_alpha.detach().exp()
    with torch.no_grad():
        a2, logp2 = before.actor.sample(batch.next_obs)
        target = soft_q_target(batch.rewards, batch.discounts, before.critic_target(batch.next_obs, a2), logp2,
                               alpha)
    critic_losses(before.critic(batch.obs, batch.actions), target).sum().backward()
    for p, q in zip(model.critic.parameters(), before.critic.parameters()):
        torch.testing.assert_close(p.grad, q.grad)
    for t_new, t_old, c_new in zip(model.critic_target.parameters(), before.critic_target.parameters(),
                                   model.critic.parameters()):
        torch.testing.assert_close(t_new, t_old + model.tau * (c_new - t_old))
    assert model.log_alpha.item() != before.log_alpha.item() and model.num_updates == 1


def test_fixed_temperature_is_not_learned():
    model = pendulum_model(ent_coef=0.1)
    model.update(random_batch(model))
    assert model.log_alpha.item() == pytest.approx(math.log(0.1)) and not model.log_alpha.requires_grad


def test_predict_scales_to_the_action_bounds():
    model = pendulum_model()
    obs = np.zeros((5, 3), np.float32)
    action, state = model.predict(obs)
    assert state is None and action.shape == (5, 1) and np.all(np.abs(action) <= 2.0)
    mean = model.actor.act(torch.zeros(1, 3), deterministic=True).item()
    assert model.predict(obs[0])[0] == pytest.approx([2.0 * mean])


def test_actor_average_is_what_predict_uses_and_is_saved(tmp_path):
    model = pendulum_model(actor_averaging=0.25)
    plain = pendulum_model()
    assert model.eval_actor is model.actor_average and plain.eval_actor is plain.actor
    model.update(random_batch(model))
    model.update(random_batch(model))
    assert all(not p.requires_grad for p in model.actor_average.parameters())
    assert any(not torch.equal(a, p) for a, p in zip(model.actor_average.parameters(), model.actor.parameters()))
    mean = model.actor_average.act(torch.zeros(1, 3), deterministic=True).item()
    assert model.predict(np.zeros(3, np.float32))[0] == pytest.approx([2.0 * mean])
    loaded = SAC.load(model.save(tmp_path / "avg.pt"), gym.make("Pendulum-v1"))
    for a, b in zip(loaded.actor_average.parameters(), model.actor_average.parameters()):
        assert torch.equal(a, b)


def test_actor_average_moves_by_its_rate():
    model = pendulum_model(actor_averaging=0.25)
    start = [p.detach().clone() for p in model.actor.parameters()]
    model.update(random_batch(model))
    for avg, s0, p in zip(model.actor_average.parameters(), start, model.actor.parameters()):
        torch.testing.assert_close(avg, s0 + 0.25 * (p.detach() - s0))


def test_learn_save_load_round_trip(tmp_path):
    model = pendulum_model()
    model.learn(60)
    assert model.num_timesteps == 60 and model.num_updates == 51 and len(model.buffer) == 60
    path = model.save(tmp_path / "sac.pt", include_buffer=True)
    loaded = SAC.load(path, gym.make("Pendulum-v1"))
    obs = np.random.default_rng(0).normal(size=(4, 3)).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs)[0], model.predict(obs)[0])
    assert loaded.num_updates == 51 and len(loaded.buffer) == 60
    batch = random_batch(model)
    torch.manual_seed(3)
    a = model.update(batch)
    torch.manual_seed(3)
    b = loaded.update(batch)
    assert {k: v.item() for k, v in a.items()} == {k: v.item() for k, v in b.items()}


def test_n_step_learning_waits_for_the_first_stored_row():
    model = SAC(gym.make("Pendulum-v1"), hidden=(8, 8), batch_size=8, learning_starts=0, n_step=3, seed=0)
    model.learn(10)  # the first 3-step row is stored at the third step; no update may run before it
    assert len(model.buffer) == 8 and model.num_updates == 8


def test_a_second_learn_goes_on_with_the_same_episodes():
    model = SAC(gym.make("Pendulum-v1"), hidden=(8, 8), buffer_size=500, learning_starts=10**6, seed=0)
    model.learn(100)
    model.learn(100)
    # Pendulum runs 200-step episodes: one episode, its rows chained, none replayed from a second reset.
    buf = model.buffer
    assert len(buf) == 200 and torch.equal(buf.next_obs[:199], buf.obs[1:200])
    with pytest.raises(ValueError, match="empty replay buffer"):
        SAC(gym.make("Pendulum-v1")).buffer.sample(4)


def test_a_vector_env_that_autoresets_in_the_same_step_is_refused():
    from gymnasium.vector import AutoresetMode

    env = gym.make_vec("Pendulum-v1", num_envs=2, vectorization_mode="sync",
                       vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})
    with pytest.raises(InputError, match="autoreset mode NEXT_STEP"):
        SAC(env)


def test_load_into_an_env_of_other_spaces_is_an_input_error(tmp_path):
    path = pendulum_model().save(tmp_path / "sac.pt")
    with pytest.raises(InputError, match="observations of 3 and actions of 1 values, but the env has 4 and 1"):
        SAC.load(path, _box_env(4, 1))


def _box_env(obs_dim: int, act_dim: int) -> gym.Env:
    class Box(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (obs_dim,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (act_dim,), np.float32)
    return Box()


def test_load_missing_or_corrupt_checkpoint_is_one_line_input_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        SAC.load(tmp_path / "nope.pt", gym.make("Pendulum-v1"))
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a readable checkpoint") as err:
        SAC.load(bad, gym.make("Pendulum-v1"))
    assert "\n" not in str(err.value)


def test_pendulum_benchmark_alternates_which_learner_runs_first(tmp_path, monkeypatch):
    from drlplan.bench import sac_pendulum

    calls = []

    def recorder(name):
        def run(seed, steps, episodes):
            calls.append((seed, name))
            return {"return": -150.0, "steps_per_s": 100.0, "wall_s": steps / 100.0}
        return run

    monkeypatch.setattr(sac_pendulum, "run_ours", recorder("ours"))
    monkeypatch.setattr(sac_pendulum, "run_sb3", recorder("sb3"))
    assert sac_pendulum.main(["--out", str(tmp_path), "--steps", "10", "--seeds", "5", "6", "7"]) == 0
    assert calls == [(5, "ours"), (5, "sb3"), (6, "sb3"), (6, "ours"), (7, "ours"), (7, "sb3")]
    table = (tmp_path / "sac_pendulum.md").read_text()
    assert "| 6 | -150.0 | 100.0 | -150.0 | 100.0 | SB3 |" in table
