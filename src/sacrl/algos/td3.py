"""TD3: Fujimoto et al. 2018 (arXiv 1802.09477), on TorchRL's ``TD3Loss``.

Clipped double Q (Sec. 4.2), target policy smoothing with noise N(0, 0.2) clipped at 0.5
(Sec. 5.3) and delayed policy updates (Sec. 5.2): the critics step on every call to
``update``; the actor and all target networks (actor and critics) every ``policy_delay``
calls. ``TD3Loss`` has no delay argument, so the counter lives here (and in the state
dict), never in the loop. Noise scales are fractions of the half action range, as in the
authors' code (``policy_noise * max_action``). The critic loss is squared error
(``l2``), summed over the two critics: 2 x the paper's mean-squared TD error per critic,
to which Adam is invariant.

Defaults follow the paper: 400-300 ReLU layers, Adam lr 1e-3 for actor and critics, tau
0.005, gamma 0.99, exploration noise N(0, 0.1). (The authors' current repository uses
256-256 and 3e-4; report 002 used the paper's values.) The actor is ``max_val * tanh`` on
the action bounds (report 002); max_val = 1 spans them.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives import SoftUpdate, TD3Loss

from sacrl.algos import nets


def _noise_scale(fraction: float, half_range: torch.Tensor) -> float | torch.Tensor:
    """fraction x half range: a float when every dimension shares one range."""
    scaled = fraction * half_range.double()
    return scaled[0].item() if bool((scaled == scaled[0]).all()) else scaled.float()


def make_td3(env, *, impl: str = "fused", **kwargs):
    """``impl=fused`` (the fast default, ``td3_fused.py``) or ``impl=torchrl`` (``TD3Loss``)."""
    if impl == "fused":
        from sacrl.algos.td3_fused import FusedTD3

        return FusedTD3(env, **kwargs)
    if impl == "torchrl":
        return TD3(env, **kwargs)
    raise ValueError(f"algo.impl={impl!r} is invalid: use fused or torchrl")


class TD3:
    """TD3 with the delayed actor and target updates counted inside the algorithm."""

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
        if precision != "fp32":
            raise ValueError(f"algo.precision={precision!r} needs algo.impl=fused")
        if int(policy_delay) < 1:
            raise ValueError(f"policy_delay must be >= 1, got {policy_delay}")
        self.device = torch.device(device)
        self.policy_delay = int(policy_delay)
        self.actor = nets.bounded_deterministic_actor(env, hidden_sizes, self.device, max_val)
        # What the collector runs: noise in RANDOM mode, the bare actor in DETERMINISTIC mode.
        self.policy = nets.gaussian_exploration(self.actor, env, exploration_noise, self.device)
        spec = env.action_spec.to(self.device)
        half_range = (spec.space.high - spec.space.low).float() / 2
        self.loss = TD3Loss(
            actor_network=self.actor,
            qvalue_network=[nets.qvalue(env, hidden_sizes, self.device) for _ in range(2)],
            action_spec=spec,
            num_qvalue_nets=2,
            policy_noise=_noise_scale(policy_noise, half_range),
            noise_clip=_noise_scale(noise_clip, half_range),
            loss_function="l2",
        )
        self.loss.make_value_estimator(gamma=gamma)
        self.target_update = SoftUpdate(self.loss, tau=tau)  # target actor and target critics
        self.actor_optimizer = torch.optim.Adam(
            self.loss.actor_network_params.values(True, True), lr=actor_lr or lr
        )
        self.critic_optimizer = torch.optim.Adam(
            self.loss.qvalue_network_params.values(True, True), lr=critic_lr or lr
        )
        self.updates = 0  # calls to update(); the actor steps when updates % delay == 0
        self.last_actor_loss = torch.zeros((), device=self.device)

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """A critic step; every ``policy_delay``-th call (the 1st, d+1-th, ...) also an actor
        step and a Polyak step of every target. ``loss_actor`` repeats the latest actor loss
        between actor steps, so every call reports the same keys."""
        batch = batch.to(self.device)  # the buffer stores on the CPU
        loss_qvalue, _ = self.loss.value_loss(batch)
        self.critic_optimizer.zero_grad(set_to_none=True)
        loss_qvalue.backward()
        self.critic_optimizer.step()
        if self.updates % self.policy_delay == 0:
            loss_actor, _ = self.loss.actor_loss(batch)  # -Q_1(s, mu(s)): Algorithm 1's actor step
            self.actor_optimizer.zero_grad(set_to_none=True)
            loss_actor.backward()
            self.actor_optimizer.step()
            self.target_update.step()
            self.last_actor_loss = loss_actor.detach()
        self.updates += 1
        return TensorDict(loss_actor=self.last_actor_loss, loss_qvalue=loss_qvalue.detach())

    def state_dict(self) -> dict:
        return {
            "loss": self.loss.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "updates": self.updates,
            "last_actor_loss": self.last_actor_loss.cpu(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.updates = int(state["updates"])
        self.last_actor_loss = state["last_actor_loss"].to(self.device)
