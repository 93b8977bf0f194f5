"""Network builders shared by the algorithms. Shapes come from the env specs, never YAML."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import InteractionType, TensorDictModule, TensorDictSequential
from tensordict.nn import interaction_type as exploration_type
from torch import nn
from torchrl.modules import (
    MLP,
    AdditiveGaussianModule,
    ProbabilisticActor,
    TanhModule,
    TanhNormal,
    ValueOperator,
)

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SAC papers clamp log sigma to this range


class ClampedGaussianHead(nn.Module):
    """Split an MLP output into (loc, scale) with log-std clamped as in the SAC papers."""

    def forward(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, log_std = out.float().chunk(2, dim=-1)  # fp32 even from a bf16 autocast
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


def gaussian_head_net(env, hidden: Sequence[int], device) -> nn.Sequential:
    """obs -> (loc, scale): an MLP and the clamped log-std head."""
    return nn.Sequential(mlp(obs_dim(env), 2 * act_dim(env), hidden, device), ClampedGaussianHead())


def tanh_gaussian_actor(env, hidden: Sequence[int], device) -> ProbabilisticActor:
    """Tanh-squashed Gaussian policy mapped onto the env's action bounds."""
    net = gaussian_head_net(env, hidden, device)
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


def bounded_deterministic_actor(
    env, hidden: Sequence[int], device, max_val: float = 1.0
) -> TensorDictSequential:
    """a = mid + max_val * half * tanh(MLP(s)): report 002's ``max_val * tanh(x)`` on the
    env's action bounds (max_val = 1 spans them, max_val < 1 a centred part of them)."""
    if not 0 < max_val <= 1:
        raise ValueError(f"max_val must be in (0, 1], got {max_val}")
    low, high = action_bounds(env, device)
    mid, half = (high + low) / 2, max_val * (high - low) / 2
    net = TensorDictModule(
        mlp(obs_dim(env), act_dim(env), hidden, device),
        in_keys=["observation"],
        out_keys=["action_preactivation"],
    )
    squash = TanhModule(["action_preactivation"], ["action"], low=mid - half, high=mid + half)
    return TensorDictSequential(net, squash)


def gaussian_exploration(actor, env, sigma: float, device) -> TensorDictSequential:
    """The actor plus N(0, (sigma * half range)^2) noise, projected onto the action bounds.

    TorchRL's module adds the noise only in RANDOM exploration mode (the collector), never
    in DETERMINISTIC mode (evaluation). sigma is constant: it is never annealed.
    """
    low, high = action_bounds(env, device)
    noise = AdditiveGaussianModule(
        spec=env.action_spec.to(device), sigma_init=float(sigma), sigma_end=float(sigma)
    ).to(device)
    noise.std = (high - low) / 2  # per-dimension scale: a fraction of each half range
    return TensorDictSequential(actor, noise)


class _TanhExploreAct(nn.Module):
    """obs -> mid + half tanh(MLP(obs)), plus N(0, std^2) noise clamped onto the bounds
    when exploring (the collector), without it otherwise (evaluation)."""

    def __init__(self, net: nn.Module, mid, half, noise_std, low, high):
        super().__init__()
        self.net = net
        buffers = dict(mid=mid, span=half, noise_std=noise_std, low=low, high=high)
        for name, value in buffers.items():
            self.register_buffer(name, value)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        action = self.mid + self.span * torch.tanh(self.net(observation))
        if exploration_type() == InteractionType.RANDOM:
            noise = self.noise_std * torch.randn_like(action)
            action = (action + noise).clamp(self.low, self.high)
        return action


def tanh_exploration_policy(
    net: nn.Module, env, sigma: float, device, max_val: float = 1.0
) -> TensorDictModule:
    """The acting half of TD3 for the collector and evaluation: the same law as
    ``bounded_deterministic_actor`` + ``gaussian_exploration`` (noise sigma x half range,
    projected onto the bounds) in one module, without TorchRL's per-call module chain
    (about 0.5 ms a frame)."""
    low, high = action_bounds(env, device)
    mid, half_range = (high + low) / 2, (high - low) / 2
    act = _TanhExploreAct(net, mid, max_val * half_range, float(sigma) * half_range, low, high)
    return TensorDictModule(act, in_keys=["observation"], out_keys=["action"])


def update_precision(precision: str, device: torch.device):
    """The autocast an update's forward pass runs under: ``fp32`` (none) or ``bf16`` (matmuls
    of the hidden layers in bfloat16; parameters, optimiser and outputs stay fp32)."""
    if precision not in ("fp32", "bf16"):
        raise ValueError(f"algo.precision={precision!r} is invalid: use fp32 or bf16")
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16")


def action_bounds(env, device) -> tuple[torch.Tensor, torch.Tensor]:
    """(low, high) of the env's action space, float32 on ``device``."""
    space = env.action_spec.space
    return space.low.to(device).float(), space.high.to(device).float()


class _SquashedGaussianAct(nn.Module):
    """obs -> action on the bounds: tanh(mu + sigma eps) when exploring, tanh(mu) otherwise."""

    def __init__(self, net: nn.Module, low: torch.Tensor, high: torch.Tensor):
        super().__init__()
        self.net = net
        self.register_buffer("low", low)
        self.register_buffer("half_range", (high - low) / 2)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        loc, scale = self.net(observation)
        if exploration_type() == InteractionType.RANDOM:
            loc = loc + scale * torch.randn_like(loc)
        return self.low + self.half_range * (torch.tanh(loc) + 1)


def squashed_gaussian_policy(net: nn.Module, env, device) -> TensorDictModule:
    """The acting half of a tanh-Gaussian actor, without building a distribution each step
    (the collector calls it once per frame; TorchRL's ``ProbabilisticActor`` costs about
    1 ms a call there). Samples the same law as ``tanh_gaussian_actor``."""
    low, high = action_bounds(env, device)
    return TensorDictModule(
        _SquashedGaussianAct(net, low, high), in_keys=["observation"], out_keys=["action"]
    )
