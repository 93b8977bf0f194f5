"""Network builders shared by the algorithms. Shapes come from the env specs, never YAML."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SAC papers clamp log sigma to this range


class ClampedGaussianHead(nn.Module):
    """Split an MLP output into (loc, scale) with log-std clamped as in the SAC papers."""

    def forward(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, log_std = out.chunk(2, dim=-1)
        return loc, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).exp()


def mlp(in_features: int, out_features: int, hidden: Sequence[int], device) -> MLP:
    return MLP(
        in_features=in_features,
        out_features=out_features,
        num_cells=list(hidden),
        activation_class=nn.ReLU,
        device=device,
    )


def obs_dim(env) -> int:
    return env.observation_spec["observation"].shape[-1]


def act_dim(env) -> int:
    return env.action_spec.shape[-1]


def tanh_gaussian_actor(env, hidden: Sequence[int], device) -> ProbabilisticActor:
    """Tanh-squashed Gaussian policy mapped onto the env's action bounds."""
    net = nn.Sequential(mlp(obs_dim(env), 2 * act_dim(env), hidden, device), ClampedGaussianHead())
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    spec = env.action_spec
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=spec,
        distribution_class=TanhNormal,
        distribution_kwargs={
            "low": spec.space.low.to(device),
            "high": spec.space.high.to(device),
        },
        return_log_prob=False,
    )


class _ConcatMLP(nn.Module):
    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([observation, action], dim=-1))


def qvalue(env, hidden: Sequence[int], device) -> ValueOperator:
    """Q(s, a): an MLP on the concatenated observation and action."""
    net = _ConcatMLP(mlp(obs_dim(env) + act_dim(env), 1, hidden, device))
    return ValueOperator(net, in_keys=["observation", "action"])


def state_value(env, hidden: Sequence[int], device) -> ValueOperator:
    """V(s): an MLP on the observation."""
    return ValueOperator(mlp(obs_dim(env), 1, hidden, device), in_keys=["observation"])
