"""Any TorchRL ``LossModule`` in sacrl's loop, chosen by ``_target_`` in YAML.

A YAML file (``conf/algo/torchrl_sac.yaml``, ``redq.yaml``, ``ddpg.yaml``, ...) names the
loss (``loss``: its ``_target_`` and its own arguments) and the networks its constructor
takes (``networks``: argument -> a builder called with the env, ``hidden_sizes`` and the
device; shapes come from the env). This adapter builds them, hands them to the loss, and
runs the step every TorchRL loss shares: the value estimator with ``gamma``, one Adam over
the loss's parameters (a param group per network, then the rest, e.g. a temperature), a
``SoftUpdate`` of whatever target networks the loss keeps, and a policy delay: terms named
in ``delayed`` step only every ``policy_delay``-th update, after the others, with the
targets (TD3's Algorithm 1; TorchRL's losses have no delay of their own). The collector runs
the loss's actor, through ``exploration`` when the actor is deterministic.

One seed a process: TorchRL's losses draw their noise inside, from the global RNG.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.modules import ValueOperator
from torchrl.objectives import SoftUpdate

from sacrl.algos.policies import act_dim, mlp, obs_dim


class TorchRLLoss:
    """The loop's interface (``base.py``) around one TorchRL loss, for K = 1 seed."""

    # One seed a process: sacrl.schema refuses runtime.seeds_per_process > 1 for this algo.

    def __init__(self, env, *, loss: Callable, networks: dict[str, Callable],
                 hidden_sizes: Sequence[int], lr: float, gamma: float, tau: float,
                 policy_delay: int, delayed: Sequence[str], exploration: Callable | None,
                 seeds: int = 1, device="cpu"):  # fmt: skip
        if seeds != 1:
            raise ValueError(f"runtime.seeds_per_process={seeds}: a TorchRL loss trains one seed")
        if int(policy_delay) < 1:
            raise ValueError(f"policy_delay must be >= 1, got {policy_delay}")
        self.device = torch.device(device)
        nets = {arg: build(env, hidden_sizes, self.device) for arg, build in networks.items()}
        if "action_spec" in inspect.signature(loss).parameters:
            nets["action_spec"] = env.action_spec.to(self.device)
        self.loss = loss(**nets)
        getattr(self.loss, "target_entropy", None)  # a buffer REDQLoss makes on first use
        self.loss.make_value_estimator(gamma=gamma)
        self.target_update = SoftUpdate(self.loss, tau=tau)
        self.optimizer = torch.optim.Adam(param_groups(self.loss, networks), lr=lr)
        actor = nets["actor_network"]
        self._policy = exploration(actor, env, self.device) if exploration else actor
        self.policy_delay, self.delayed = int(policy_delay), tuple(delayed)
        self.updates = 0
        self.last: dict[str, torch.Tensor] = {}  # the delayed terms at their latest step

    def policy(self, k: int):
        return self._policy

    def draw_noise(self, updates: int, batch_size: int) -> None:
        return None  # the loss draws its own, from the global RNG

    def update(self, batches: Sequence[TensorDictBase], noise=None) -> TensorDictBase:
        """One step: the loss's terms but the delayed ones; every ``policy_delay``-th
        step also the delayed ones (a second pass, on the just-updated networks) and the
        Polyak step. Returns the loss's scalar outputs, [1]."""
        (batch,) = batches
        batch = batch.to(self.device)  # the buffer stores on the CPU
        out = self._step(batch, lambda key: key not in self.delayed)
        if self.updates % self.policy_delay == 0:
            if self.delayed:
                self.last = self._step(batch, lambda key: key in self.delayed)
                self.last = {key: self.last[key] for key in self.delayed}
            self.target_update.step()
        self.updates += 1
        scalars = {key: value for key, value in out.items() if value.ndim == 0}
        return TensorDict({**scalars, **self.last}, []).unsqueeze(0)

    def _step(self, batch: TensorDictBase, trains: Callable[[str], bool]) -> TensorDictBase:
        out = self.loss(batch)
        terms = [out[key] for key in out.keys() if key.startswith("loss_") and trains(key)]
        self.optimizer.zero_grad(set_to_none=True)
        torch.stack(terms).sum().backward()
        self.optimizer.step()
        return out.detach()

    def seed_state(self, k: int) -> dict:
        return {
            "loss": self.loss.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "updates": self.updates,
            "last": {key: value.cpu() for key, value in self.last.items()},
        }

    def load_seed_state(self, k: int, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.updates = int(state["updates"])
        self.last = {key: value.to(self.device) for key, value in state["last"].items()}


def param_groups(loss: nn.Module, networks: Sequence[str]) -> list[dict]:
    """A param group per network (its trained parameters), then the loss's others."""
    groups, seen = [], set()
    for arg in networks:
        params = getattr(loss, f"{arg}_params", None)
        params = [] if params is None else params.values(True, True)
        own = [p for p in params if p.requires_grad]
        if own:
            groups.append({"params": own})
            seen.update(id(p) for p in own)
    rest = [p for p in loss.parameters() if p.requires_grad and id(p) not in seen]
    return groups + ([{"params": rest}] if rest else [])


class _ConcatMLP(nn.Module):
    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([observation, action], dim=-1))


def qvalue(env, hidden_sizes: Sequence[int], device) -> ValueOperator:
    """Q(s, a): an MLP on the concatenated observation and action."""
    net = _ConcatMLP(mlp(obs_dim(env) + act_dim(env), 1, hidden_sizes, device))
    return ValueOperator(net, in_keys=["observation", "action"])


def state_value(env, hidden_sizes: Sequence[int], device) -> ValueOperator:
    """V(s): an MLP on the observation."""
    return ValueOperator(mlp(obs_dim(env), 1, hidden_sizes, device), in_keys=["observation"])
