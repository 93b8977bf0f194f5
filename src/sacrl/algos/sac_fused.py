"""SAC (2018b) with the whole update written as a few batched kernels: the fast default.

The same equations as TorchRL's ``SACLoss`` with ``loss_function="l2"`` (the tests check
both against the paper on one batch), but the twin Q networks and their targets are stacked
(``StackedMLP``), the update is one backward and one Adam step for every network, and each
network's parameters live in one flat buffer (``flat.py``), so Adam, the gradient reset and
the Polyak update are one kernel per buffer. No tensordict work happens inside the step, so it also
compiles cleanly (``compile=true``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase

from sacrl.algos import nets
from sacrl.algos.flat import flatten_
from sacrl.algos.stacked import StackedMLP

HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


class FusedSAC:
    """SAC with learned (or fixed) temperature; ``policy`` samples without a distribution
    object (``nets.squashed_gaussian_policy``), which the collector calls every frame."""

    def __init__(
        self,
        env,
        *,
        hidden_sizes: Sequence[int] = (256, 256),
        lr: float = 3e-4,
        actor_lr: float | None = None,
        critic_lr: float | None = None,
        alpha_lr: float | None = None,
        gamma: float = 0.99,
        tau: float = 0.005,
        alpha_init: float = 1.0,
        learn_alpha: bool = True,
        target_entropy: float | str = "auto",
        compile: bool = False,
        precision: str = "fp32",
        device: str | torch.device = "cpu",
    ):
        self.device = torch.device(device)
        self.precision = nets.update_precision(precision, self.device)
        self.gamma, self.tau = gamma, tau
        self.actor_net = nets.gaussian_head_net(env, hidden_sizes, self.device)
        self.policy = nets.squashed_gaussian_policy(self.actor_net, env, self.device)
        o, a = nets.obs_dim(env), nets.act_dim(env)
        self.q = StackedMLP(2, o + a, 1, hidden_sizes, device=self.device)
        self.q_target = StackedMLP(2, o + a, 1, hidden_sizes, device=self.device)
        self.q_target.load_state_dict(self.q.state_dict())
        self.q_target.requires_grad_(False)
        self.log_alpha = torch.tensor(
            math.log(alpha_init), device=self.device, requires_grad=learn_alpha
        )
        self.target_entropy = float(-a if target_entropy == "auto" else target_entropy)
        self.low, self.high = nets.action_bounds(env, self.device)
        self.flat_actor = flatten_(self.actor_net.parameters())
        self.flat_q = flatten_(self.q.parameters())
        self.flat_q_target = flatten_(self.q_target.parameters())
        groups = [
            {"params": [self.flat_actor], "lr": actor_lr or lr},
            {"params": [self.flat_q], "lr": critic_lr or lr},
        ]
        if learn_alpha:
            self.log_alpha.grad = torch.zeros_like(self.log_alpha)
            groups.append({"params": [self.log_alpha], "lr": alpha_lr or lr})
        self.grads = [g["params"][0].grad for g in groups]
        self.optimizer = torch.optim.Adam(groups, lr=lr, fused=True)
        self._step = torch.compile(self._update_tensors) if compile else self._update_tensors

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised squashed-Gaussian action and its log-probability."""
        return squashed_sample(self.actor_net, obs, self.low, self.high)

    def losses(self, obs, act, reward, next_obs, terminated) -> dict[str, torch.Tensor]:
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():  # y = r + gamma (1 - d) (min_i Q'_i(s', a') - alpha log pi(a'|s'))
            next_act, next_logp = self.sample(next_obs)
            q_next = self.q_target(torch.cat([next_obs, next_act], -1)).squeeze(-1).min(0)[0]
            y = reward + self.gamma * (1 - terminated) * (q_next - alpha * next_logp)
        act_pi, logp = self.sample(obs)
        q_data = self.q(torch.cat([obs, act], -1)).squeeze(-1)
        frozen = [(w.detach(), b.detach()) for w, b in self.q.layers()]
        x_pi = torch.cat([obs, act_pi], -1).unsqueeze(0).repeat(2, 1, 1)
        q_pi = StackedMLP.apply_layers(frozen, x_pi).squeeze(-1).min(0)[0]
        return {
            "loss_qvalue": (q_data - y).pow(2).mean(-1).sum(),  # sum_i mean (Q_i - y)^2
            "loss_actor": (alpha * logp - q_pi).mean(),
            "loss_alpha": -(self.log_alpha * (logp.detach() + self.target_entropy)).mean(),
            "alpha": alpha,
            "entropy": -logp.detach().mean(),
        }

    def _update_tensors(self, obs, act, reward, next_obs, terminated) -> torch.Tensor:
        with self.precision:
            out = self.losses(obs, act, reward, next_obs, terminated)
        torch._foreach_zero_(self.grads)  # in place: the parameters' grads are views
        (out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]).backward()
        self.optimizer.step()
        with torch.no_grad():
            self.flat_q_target.lerp_(self.flat_q, self.tau)
        return torch.stack([out[k].detach() for k in KEYS])

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One gradient step on every network; returns the loss terms, alpha and entropy."""
        values = self._step(*unpack(batch, self.device))
        return TensorDict(dict(zip(KEYS, values.unbind(0), strict=True)), batch_size=[])

    def state_dict(self) -> dict:
        return {
            "actor": self.actor_net.state_dict(),
            "q": self.q.state_dict(),
            "q_target": self.q_target.state_dict(),
            "log_alpha": self.log_alpha.detach().clone(),
            "optimizer": self.optimizer.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor_net.load_state_dict(state["actor"])
        self.q.load_state_dict(state["q"])
        self.q_target.load_state_dict(state["q_target"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.optimizer.load_state_dict(state["optimizer"])


def squashed_sample(actor_net, obs, low, high) -> tuple[torch.Tensor, torch.Tensor]:
    """A reparameterised draw of the actor's squashed Gaussian at ``obs`` (see ``squash``)."""
    loc, scale = actor_net(obs)
    return squash(loc, scale, torch.randn_like(loc), low, high)


def squash(loc, scale, eps, low, high) -> tuple[torch.Tensor, torch.Tensor]:
    """a = low + (high - low) (tanh(mu + sigma eps) + 1) / 2 for the noise ``eps``
    (~ N(0, I)), and log pi(a|s) of that draw (Gaussian density, tanh and affine Jacobians)."""
    u = loc + scale * eps
    log_prob = -0.5 * eps.pow(2) - scale.log() - HALF_LOG_2PI
    log_prob = log_prob - 2 * (math.log(2) - u - F.softplus(-2 * u))  # tanh Jacobian
    half_range = (high - low) / 2
    action = low + half_range * (torch.tanh(u) + 1)
    return action, (log_prob - half_range.log()).sum(-1)


KEYS = ("loss_qvalue", "loss_actor", "loss_alpha", "alpha", "entropy")


def unpack(batch: TensorDictBase, device) -> tuple[torch.Tensor, ...]:
    """(obs, action, reward, next_obs, terminated) as plain tensors on ``device``."""
    nxt = batch.get("next")
    return (
        batch.get("observation").to(device),
        batch.get("action").to(device),
        nxt.get("reward").squeeze(-1).to(device),
        nxt.get("observation").to(device),
        nxt.get("terminated").squeeze(-1).to(device, torch.float32),
    )
