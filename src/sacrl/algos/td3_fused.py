"""TD3 with its updates written as a few batched kernels: the fast default (``impl=fused``).

The same algorithm as ``td3.TD3`` on TorchRL's ``TD3Loss`` (the tests run both side by
side on the same weights and noise), in the same order: a critic step on every call; on
the 1st, (d+1)-th, ... call an actor step on -Q_1(s, mu(s)) with the just-updated critics,
then a Polyak step of the target actor and target critics. The twin critics and their
targets are stacked (``StackedMLP``), each network's parameters live in one flat buffer
(``flat.py``) so Adam, the gradient reset and the Polyak step are one kernel per buffer, and
no tensordict work happens inside a step. ``precision=bf16`` runs the forward passes under a
bfloat16 autocast as ``sac_fused`` does: hidden layers in bf16, Q values, actions, weights and
Adam in fp32.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase

from sacrl.algos import nets
from sacrl.algos.flat import flatten_
from sacrl.algos.sac_fused import unpack
from sacrl.algos.stacked import StackedMLP


class FusedTD3:
    """Twin critics, delayed actor and targets, clipped target smoothing, exploration noise."""

    def __init__(
        self,
        env,
        *,
        hidden_sizes: Sequence[int] = (400, 300),
        lr: float = 1e-3,
        actor_lr: float | None = None,
        critic_lr: float | None = None,
        gamma: float = 0.99,
        tau: float = 0.005,
        policy_noise: float = 0.2,
        noise_clip: float = 0.5,
        policy_delay: int = 2,
        exploration_noise: float = 0.1,
        max_val: float = 1.0,
        precision: str = "fp32",
        device: str | torch.device = "cpu",
    ):
        if int(policy_delay) < 1:
            raise ValueError(f"policy_delay must be >= 1, got {policy_delay}")
        self.device = torch.device(device)
        self.precision = nets.update_precision(precision, self.device)
        self.gamma, self.tau, self.policy_delay = gamma, tau, int(policy_delay)
        self.exploration_noise, self.max_val = exploration_noise, max_val
        # The acting policy (collector, evaluation) shares its MLP with the update.
        self.actor = nets.bounded_deterministic_actor(env, hidden_sizes, self.device, max_val)
        self.actor_mlp = self.actor[0].module
        self.policy = nets.tanh_exploration_policy(
            self.actor_mlp, env, exploration_noise, self.device, max_val
        )
        o, a = nets.obs_dim(env), nets.act_dim(env)
        self.actor_target = nets.mlp(o, a, hidden_sizes, self.device)
        self.actor_target.load_state_dict(self.actor_mlp.state_dict())
        self.q = StackedMLP(2, o + a, 1, hidden_sizes, device=self.device)
        self.q_target = StackedMLP(2, o + a, 1, hidden_sizes, device=self.device)
        self.q_target.load_state_dict(self.q.state_dict())
        for target in (self.actor_target, self.q_target):
            target.requires_grad_(False)

        self.low, self.high = nets.action_bounds(env, self.device)
        mid, half_range = (self.high + self.low) / 2, (self.high - self.low) / 2
        self.act_mid, self.act_half = mid, max_val * half_range  # a = mid + half tanh(x)
        self.policy_noise = policy_noise * half_range  # fractions of the half action range
        self.noise_clip = noise_clip * half_range

        self.flat_actor = flatten_(self.actor_mlp.parameters())
        self.flat_q = flatten_(self.q.parameters())
        self.flat_actor_target = flatten_(self.actor_target.parameters())
        self.flat_q_target = flatten_(self.q_target.parameters())
        self.actor_optimizer = torch.optim.Adam([self.flat_actor], lr=actor_lr or lr, fused=True)
        self.critic_optimizer = torch.optim.Adam([self.flat_q], lr=critic_lr or lr, fused=True)
        self.updates = 0
        self.last_actor_loss = torch.zeros((), device=self.device)

    def action_of(self, mlp: torch.nn.Module, obs: torch.Tensor) -> torch.Tensor:
        """mid + half tanh(mlp(obs)): the bounded action of an actor MLP (or a stack of them)."""
        return self.act_mid + self.act_half * torch.tanh(mlp(obs).float())

    def critic_loss(self, obs, act, reward, next_obs, terminated) -> torch.Tensor:
        """sum_i mean_b (Q_i(s, a) - y)^2, y = r + gamma (1 - d) min_i Q'_i(s', a'), with
        a' = clamp(mu'(s') + clamp(noise, -c, c)) (Eq. 14)."""
        noise = (torch.randn_like(act) * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)
        with torch.no_grad():
            next_act = self.action_of(self.actor_target, next_obs) + noise
            next_act = next_act.clamp(self.low, self.high)
            q_next = self.q_target(torch.cat([next_obs, next_act], -1)).squeeze(-1).min(0)[0]
            y = reward + self.gamma * (1 - terminated) * q_next
        q = self.q(torch.cat([obs, act], -1)).squeeze(-1)
        return (q - y).pow(2).mean(-1).sum()

    def actor_loss(self, obs: torch.Tensor) -> torch.Tensor:
        """-mean Q_1(s, mu(s)), the critic's weights held fixed."""
        x = torch.cat([obs, self.action_of(self.actor_mlp, obs)], -1)
        *hidden, (w_out, b_out) = self.q.layers()
        for w, b in hidden:
            x = torch.relu(F.linear(x, w[0].detach(), b[0, 0].detach()))
        w_out, b_out = w_out[0].detach(), b_out[0, 0].detach()
        if not torch.is_autocast_enabled(x.device.type):  # fp32: no context to enter
            return -F.linear(x, w_out, b_out).squeeze(-1).mean()
        with torch.autocast(x.device.type, enabled=False):  # Q_1 in fp32, as in the critics
            return -F.linear(x.float(), w_out, b_out).squeeze(-1).mean()

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """A critic step; every ``policy_delay``-th call also an actor step and a Polyak step
        of every target. ``loss_actor`` repeats the latest actor loss between actor steps."""
        obs, act, reward, next_obs, terminated = unpack(batch, self.device)
        loss_q = delayed_step(
            self,
            lambda: self.critic_loss(obs, act, reward, next_obs, terminated),
            lambda: self.actor_loss(obs),
        )
        return TensorDict(loss_actor=self.last_actor_loss, loss_qvalue=loss_q)

    def state_dict(self) -> dict:
        return {
            "actor": self.actor_mlp.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "q": self.q.state_dict(),
            "q_target": self.q_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "updates": self.updates,
            "last_actor_loss": self.last_actor_loss.cpu(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor_mlp.load_state_dict(state["actor"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.q.load_state_dict(state["q"])
        self.q_target.load_state_dict(state["q_target"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.updates = int(state["updates"])
        self.last_actor_loss = state["last_actor_loss"].to(self.device)


def delayed_step(algo, critic_loss, actor_loss) -> torch.Tensor:
    """TD3's step on ``algo`` (``FusedTD3`` or ``td3_seeds.SeedStackedTD3``): a critic step
    on ``critic_loss()``; on every ``policy_delay``-th call also an actor step on
    ``actor_loss()`` and a Polyak step of every target. Losses may be per seed (summed for
    the step). Returns the detached critic loss; ``algo.last_actor_loss`` keeps the latest
    actor loss."""
    with algo.precision:
        loss_q = critic_loss()
    algo.flat_q.grad.zero_()
    loss_q.sum().backward()
    algo.critic_optimizer.step()
    if algo.updates % algo.policy_delay == 0:
        with algo.precision:
            loss_actor = actor_loss()
        algo.flat_actor.grad.zero_()
        loss_actor.sum().backward()
        algo.actor_optimizer.step()
        with torch.no_grad():
            algo.flat_actor_target.lerp_(algo.flat_actor, algo.tau)
            algo.flat_q_target.lerp_(algo.flat_q, algo.tau)
        algo.last_actor_loss = loss_actor.detach()
    algo.updates += 1
    return loss_q.detach()
