"""SAC-V (Haarnoja et al. 2018, arXiv 1801.01290) as a TorchRL ``LossModule`` of our own,
for the TorchRL adapter (``torchrl_loss.py``, ``algo=torchrl_sac_v``): the paper's equations
(``sac_v.py`` states them), each loss reaching only its own network's parameters.

TorchRL's ``SACLoss`` with a value network is not this paper: it trains each Q on half the
batch, builds V's target from target Qs and fails on odd batch sizes.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules.distributions.utils import rsample_and_log_prob
from torchrl.objectives import LossModule, ValueEstimators
from torchrl.objectives.utils import dispatch_value_estimator

from sacrl.algos.sac_v import ACTOR_Q


class SACVLoss(LossModule):
    """The three losses of SAC-V (2018), each reaching only its own network's parameters."""

    @dataclass
    class _AcceptedKeys:
        action: NestedKey = "action"
        value: NestedKey = "state_value"
        state_action_value: NestedKey = "state_action_value"
        reward: NestedKey = "reward"
        done: NestedKey = "done"
        terminated: NestedKey = "terminated"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    default_value_estimator = ValueEstimators.TD0

    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams
    qvalue_network: TensorDictModule
    qvalue_network_params: TensorDictParams
    target_qvalue_network_params: TensorDictParams
    value_network: TensorDictModule
    value_network_params: TensorDictParams
    target_value_network_params: TensorDictParams

    def __init__(
        self,
        actor_network: TensorDictModule,
        qvalue_network: TensorDictModule,
        value_network: TensorDictModule,
        *,
        num_qvalue_nets: int,
        alpha: float,
        reward_scale: float,
        actor_q: str,
    ):
        if actor_q not in ACTOR_Q:
            raise ValueError(f"actor_q must be one of {ACTOR_Q}, got {actor_q!r}")
        super().__init__()
        self.convert_to_functional(actor_network, "actor_network")
        self.convert_to_functional(qvalue_network, "qvalue_network", expand_dim=num_qvalue_nets)
        self.convert_to_functional(value_network, "value_network", create_target_params=True)
        device = next(iter(self.parameters())).device
        self.register_buffer("alpha", torch.tensor(float(alpha), device=device))
        self.register_buffer("reward_scale", torch.tensor(float(reward_scale), device=device))
        self.actor_q = actor_q
        self.num_qvalue_nets = num_qvalue_nets

    def make_value_estimator(self, value_type: ValueEstimators = None, **hyperparams):
        """TD(0): the target r + gamma (1 - terminated) V_target(s') of Eq. 8."""
        value_type, hp = self._prepare_value_estimator_kwargs(value_type, **hyperparams)
        if value_type is None:
            return self
        keys = {k: getattr(self.tensor_keys, k) for k in ("value", "reward", "done", "terminated")}
        dispatch_value_estimator(
            self, value_type, supported=(ValueEstimators.TD0,), tensor_keys=keys, **hp
        )
        return self

    def _q(self, i: int, obs: torch.Tensor, action: torch.Tensor, detach: bool) -> torch.Tensor:
        params = self.qvalue_network_params[i]
        td = TensorDict({"observation": obs, self.tensor_keys.action: action}, obs.shape[:-1])
        with (params.detach() if detach else params).to_module(self.qvalue_network):
            return self.qvalue_network(td)[self.tensor_keys.state_action_value].squeeze(-1)

    def _v(self, obs: torch.Tensor, params: TensorDictBase) -> torch.Tensor:
        td = TensorDict({"observation": obs}, obs.shape[:-1])
        with params.to_module(self.value_network):
            return self.value_network(td)[self.tensor_keys.value].squeeze(-1)

    def _policy_sample(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """a = f(eps; s) reparameterised, and log pi(a|s) of that same draw."""
        with (
            set_exploration_type(ExplorationType.RANDOM),
            self.actor_network_params.to_module(self.actor_network),
        ):
            dist = self.actor_network.get_dist(tensordict.select(*self.actor_network.in_keys))
            return rsample_and_log_prob(dist)

    def qvalue_loss(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Eq. 7-8, summed over the Q networks; each Q sees the whole batch."""
        obs, action = tensordict["observation"], tensordict[self.tensor_keys.action]
        nxt = tensordict["next"]
        with torch.no_grad():
            v_next = self._v(nxt["observation"], self.target_value_network_params)
        td = TensorDict(
            {
                "next": {
                    self.tensor_keys.reward: self.reward_scale * nxt[self.tensor_keys.reward],
                    self.tensor_keys.done: nxt[self.tensor_keys.done],
                    self.tensor_keys.terminated: nxt[self.tensor_keys.terminated],
                }
            },
            tensordict.batch_size,
        )
        target = self.value_estimator.value_estimate(td, next_value=v_next.unsqueeze(-1))
        target = target.squeeze(-1)
        losses = [
            0.5 * (self._q(i, obs, action, detach=False) - target).pow(2).mean()
            for i in range(self.num_qvalue_nets)
        ]
        return torch.stack(losses).sum()

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict["observation"]
        action, log_prob = self._policy_sample(tensordict)
        # Q networks detached: Eq. 12's gradient reaches the actor through the action only.
        q_pi = [self._q(i, obs, action, detach=True) for i in range(self.num_qvalue_nets)]
        min_q_pi = torch.stack(q_pi).min(0).values
        actor_q = min_q_pi if self.actor_q == "min" else q_pi[0]
        loss_actor = (self.alpha * log_prob - actor_q).mean()  # Eq. 12
        v_target = (min_q_pi - self.alpha * log_prob).detach()  # Eq. 5's regression target
        loss_value = 0.5 * (self._v(obs, self.value_network_params) - v_target).pow(2).mean()
        return TensorDict(
            loss_actor=loss_actor,
            loss_qvalue=self.qvalue_loss(tensordict),
            loss_value=loss_value,
            alpha=self.alpha.clone(),
            entropy=-log_prob.detach().mean(),
        )
