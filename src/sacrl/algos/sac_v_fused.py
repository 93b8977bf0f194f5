"""SAC-V (2018) with the update written as a few batched kernels: the fast default.

The same equations as ``sac_v.SACVLoss`` (see that module for them and for how the reward
scale relates to alpha; the tests run both side by side on the same weights and noise): the
twin Q networks are stacked (``StackedMLP``), each network's parameters live in one flat
buffer (``flat.py``), the three losses take one backward and one fused Adam step, and the
Polyak step of the target V is one ``lerp``. No tensordict work happens inside the step.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase

from sacrl.algos import nets
from sacrl.algos.flat import flatten_
from sacrl.algos.sac_fused import squashed_sample, unpack
from sacrl.algos.sac_v import ACTOR_Q
from sacrl.algos.stacked import StackedMLP

KEYS = ("loss_actor", "loss_qvalue", "loss_value", "alpha", "entropy")


class FusedSACV:
    """Actor, twin Q, V and target V (the only target network); fixed temperature."""

    def __init__(
        self,
        env,
        *,
        hidden_sizes: Sequence[int] = (256, 256),
        lr: float = 3e-4,
        actor_lr: float | None = None,
        critic_lr: float | None = None,
        value_lr: float | None = None,
        gamma: float = 0.99,
        tau: float = 0.005,
        alpha: float = 1.0,
        reward_scale: float = 1.0,
        actor_q: str = "min",
        device: str | torch.device = "cpu",
    ):
        if actor_q not in ACTOR_Q:
            raise ValueError(f"actor_q must be one of {ACTOR_Q}, got {actor_q!r}")
        self.device = torch.device(device)
        self.gamma, self.tau, self.actor_q = gamma, tau, actor_q
        self.alpha = torch.tensor(float(alpha), device=self.device)
        self.reward_scale = float(reward_scale)
        self.actor_net = nets.gaussian_head_net(env, hidden_sizes, self.device)
        self.policy = nets.squashed_gaussian_policy(self.actor_net, env, self.device)
        o, a = nets.obs_dim(env), nets.act_dim(env)
        self.q = StackedMLP(2, o + a, 1, hidden_sizes, device=self.device)
        self.v = nets.mlp(o, 1, hidden_sizes, self.device)
        self.v_target = nets.mlp(o, 1, hidden_sizes, self.device)
        self.v_target.load_state_dict(self.v.state_dict())
        self.v_target.requires_grad_(False)
        self.low, self.high = nets.action_bounds(env, self.device)
        self.flat_actor = flatten_(self.actor_net.parameters())
        self.flat_q = flatten_(self.q.parameters())
        self.flat_v = flatten_(self.v.parameters())
        self.flat_v_target = flatten_(self.v_target.parameters())
        groups = [(self.flat_actor, actor_lr), (self.flat_q, critic_lr), (self.flat_v, value_lr)]
        self.optimizer = torch.optim.Adam(
            [{"params": [p], "lr": g or lr} for p, g in groups], lr=lr, fused=True
        )
        self.grads = [p.grad for p, _ in groups]

    def losses(self, obs, act, reward, next_obs, terminated) -> dict[str, torch.Tensor]:
        with torch.no_grad():  # Eq. 8: r_s r + gamma (1 - d) V_target(s')
            v_next = self.v_target(next_obs).squeeze(-1)
            y = self.reward_scale * reward + self.gamma * (1 - terminated) * v_next
        q_data = self.q(torch.cat([obs, act], -1)).squeeze(-1)
        loss_q = 0.5 * (q_data - y).pow(2).mean(-1).sum()  # Eq. 7, each Q on the whole batch
        act_pi, logp = squashed_sample(self.actor_net, obs, self.low, self.high)
        frozen = [(w.detach(), b.detach()) for w, b in self.q.layers()]
        x_pi = torch.cat([obs, act_pi], -1).unsqueeze(0).expand(2, -1, -1)
        q_pi = StackedMLP.apply_layers(frozen, x_pi).squeeze(-1)
        min_q_pi = q_pi.min(0)[0]
        actor_q = min_q_pi if self.actor_q == "min" else q_pi[0]
        v_target = (min_q_pi - self.alpha * logp).detach()  # Eq. 5's regression target
        return {
            "loss_actor": (self.alpha * logp - actor_q).mean(),  # Eq. 12
            "loss_qvalue": loss_q,
            "loss_value": 0.5 * (self.v(obs).squeeze(-1) - v_target).pow(2).mean(),
            "alpha": self.alpha,
            "entropy": -logp.detach().mean(),
        }

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One gradient step on every network, then the Polyak step of the target V."""
        out = self.losses(*unpack(batch, self.device))
        torch._foreach_zero_(self.grads)  # in place: the parameters' grads are views
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_value"]).backward()
        self.optimizer.step()
        with torch.no_grad():
            self.flat_v_target.lerp_(self.flat_v, self.tau)
        return TensorDict({k: out[k].detach() for k in KEYS}, batch_size=[])

    def state_dict(self) -> dict:
        return {
            "actor": self.actor_net.state_dict(),
            "q": self.q.state_dict(),
            "v": self.v.state_dict(),
            "v_target": self.v_target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor_net.load_state_dict(state["actor"])
        self.q.load_state_dict(state["q"])
        self.v.load_state_dict(state["v"])
        self.v_target.load_state_dict(state["v_target"])
        self.optimizer.load_state_dict(state["optimizer"])
