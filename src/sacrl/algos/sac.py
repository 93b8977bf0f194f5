"""SAC with learned (or fixed) temperature: Haarnoja et al. 2018b, TorchRL's ``SACLoss``.

Twin Q networks with Polyak-averaged targets; the critic loss is squared error (``l2``), as
in the paper, not TorchRL's smooth-L1 default. TorchRL's critic loss is
``sum_i mean_b (Q_i - y)^2``, i.e. twice the paper's J_Q per network; Adam is invariant to
that constant factor.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.objectives import SACLoss, SoftUpdate

from sacrl.algos import nets


def make_sac(env, *, impl: str = "fused", **kwargs):
    """``impl=fused`` (the fast default, ``sac_fused.py``) or ``impl=torchrl`` (``SACLoss``)."""
    if impl == "fused":
        from sacrl.algos.sac_fused import FusedSAC

        return FusedSAC(env, **kwargs)
    if impl == "torchrl":
        return SAC(env, **kwargs)
    raise ValueError(f"algo.impl={impl!r} is invalid: use fused or torchrl")


class SAC:
    """SAC (v2) on TorchRL's ``SACLoss``: actor, twin Q, temperature, one optimiser."""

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
        if precision != "fp32":
            raise ValueError(f"algo.precision={precision!r} needs algo.impl=fused")
        self.device = torch.device(device)
        self.policy = nets.tanh_gaussian_actor(env, hidden_sizes, self.device)
        qnet = nets.qvalue(env, hidden_sizes, self.device)
        self.loss = SACLoss(
            actor_network=self.policy,
            qvalue_network=qnet,
            num_qvalue_nets=2,
            loss_function="l2",
            alpha_init=alpha_init,
            fixed_alpha=not learn_alpha,
            target_entropy=target_entropy,
            action_spec=env.action_spec,
        )
        self.loss.make_value_estimator(gamma=gamma)
        self.target_update = SoftUpdate(self.loss, tau=tau)
        groups = [
            {
                "params": list(self.loss.actor_network_params.values(True, True)),
                "lr": actor_lr or lr,
            },
            {
                "params": list(self.loss.qvalue_network_params.values(True, True)),
                "lr": critic_lr or lr,
            },
        ]
        if learn_alpha:
            groups.append({"params": [self.loss.log_alpha], "lr": alpha_lr or lr})
        self.optimizer = torch.optim.Adam(groups, lr=lr)
        self._loss_fn = torch.compile(self.loss) if compile else self.loss

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One gradient step on every network; returns the loss terms, alpha and entropy."""
        out = self._loss_fn(batch)
        total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        self.optimizer.step()
        self.target_update.step()
        return out.detach()

    def state_dict(self) -> dict:
        return {"loss": self.loss.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optimizer.load_state_dict(state["optimizer"])
