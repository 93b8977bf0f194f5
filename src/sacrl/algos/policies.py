"""What the collector and the evaluation run: the native algorithms' acting modules, and the
TorchRL actors that ``torchrl_loss.py`` hands to TorchRL's losses. Shapes come from the env
specs, never from YAML."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict.nn import InteractionType, TensorDictModule, TensorDictSequential
from tensordict.nn import interaction_type as exploration_type
from torch import nn
from torchrl.modules import (
    MLP,
    AdditiveGaussianModule,
    ProbabilisticActor,
    TanhModule,
    TanhNormal,
)

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SAC papers clamp log sigma to this range
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def obs_dim(env) -> int:
    return env.observation_spec["observation"].shape[-1]


def act_dim(env) -> int:
    return env.action_spec.shape[-1]


def action_bounds(env, device) -> tuple[torch.Tensor, torch.Tensor]:
    """(low, high) of the env's action space, float32 on ``device``."""
    space = env.action_spec.space
    return space.low.to(device).float(), space.high.to(device).float()


def gaussian_head(out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Split an actor's output into (loc, scale), log-std clamped as in the SAC papers."""
    loc, log_std = out.chunk(2, dim=-1)
    return loc, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).exp()


def squash(loc, scale, eps, low, high) -> tuple[torch.Tensor, torch.Tensor]:
    """a = low + (high - low) (tanh(mu + sigma eps) + 1) / 2 for the noise ``eps``
    (~ N(0, I)), and log pi(a|s) of that draw (Gaussian density, tanh and affine Jacobians)."""
    u = loc + scale * eps
    log_prob = -0.5 * eps.pow(2) - scale.log() - HALF_LOG_2PI
    log_prob = log_prob - 2 * (math.log(2) - u - F.softplus(-2 * u))  # tanh Jacobian
    half_range = (high - low) / 2
    action = low + half_range * (torch.tanh(u) + 1)
    return action, (log_prob - half_range.log()).sum(-1)


class _SquashedGaussianAct(nn.Module):
    """obs -> action on the bounds: tanh(mu + sigma eps) when exploring, tanh(mu) otherwise."""

    def __init__(self, net: nn.Module, low: torch.Tensor, high: torch.Tensor):
        super().__init__()
        self.net = net
        self.register_buffer("low", low)
        self.register_buffer("half_range", (high - low) / 2)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        if exploration_type() != InteractionType.RANDOM:
            return self.deterministic_rows(observation)
        loc, scale = gaussian_head(self.net(observation))
        loc = loc + scale * torch.randn_like(loc)
        return self.low + self.half_range * (torch.tanh(loc) + 1)

    def deterministic_rows(self, observation: torch.Tensor) -> torch.Tensor:
        """The evaluation's action, tanh(mu) on the bounds, each row from ``rows_of``."""
        loc, _ = gaussian_head(rows_of(self.net, observation))
        return self.low + self.half_range * (torch.tanh(loc) + 1)


def squashed_gaussian_policy(net: nn.Module, low, high) -> TensorDictModule:
    """SAC's acting half for an actor ``net`` (obs -> [loc, log std]), without building a
    distribution each step (the collector calls it once per frame; TorchRL's
    ``ProbabilisticActor`` costs about 1 ms a call there). The law of ``squash``."""
    act = _SquashedGaussianAct(net, low, high)
    return TensorDictModule(act, in_keys=["observation"], out_keys=["action"])


class _TanhExploreAct(nn.Module):
    """obs -> mid + half tanh(MLP(obs)), plus N(0, std^2) noise clamped onto the bounds
    when exploring (the collector), without it otherwise (evaluation)."""

    def __init__(self, net: nn.Module, mid, half, noise_std, low, high):
        super().__init__()
        self.net = net
        buffers = dict(mid=mid, span=half, noise_std=noise_std, low=low, high=high)
        for name, value in buffers.items():
            self.register_buffer(name, value)

    def deterministic_rows(self, observation: torch.Tensor) -> torch.Tensor:
        """The evaluation's action, mid + half tanh(net(obs)), each row from ``rows_of``."""
        return self.mid + self.span * torch.tanh(rows_of(self.net, observation))

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        if exploration_type() != InteractionType.RANDOM:
            return self.deterministic_rows(observation)
        action = self.mid + self.span * torch.tanh(self.net(observation))
        noise = self.noise_std * torch.randn_like(action)
        return (action + noise).clamp(self.low, self.high)


def tanh_exploration_policy(net: nn.Module, low, high, sigma: float, max_val: float):
    """TD3's acting half: mid + max_val half tanh(net(obs)), exploring with N(0, (sigma x
    half range)^2) projected onto the bounds; in one module, without TorchRL's per-call
    module chain (about 0.5 ms a frame)."""
    mid, half_range = (high + low) / 2, (high - low) / 2
    act = _TanhExploreAct(net, mid, max_val * half_range, float(sigma) * half_range, low, high)
    return TensorDictModule(act, in_keys=["observation"], out_keys=["action"])


def rows_of(net: nn.Module, observation: torch.Tensor) -> torch.Tensor:
    """The net's output for observation [..., in], every row through the net's ``rows``
    (a ``Member``'s one-row matmuls in one call) where it has them: so one evaluation
    episode, stepped alone or beside others (``sacrl.evaluation.lockstep_episodes``), gets
    the same numbers. The collector's exploring forward keeps the net's own ``forward``."""
    rows = getattr(net, "rows", None)
    if rows is None:
        return net(observation)
    out = rows(observation.reshape(-1, observation.shape[-1]))
    return out.reshape(*observation.shape[:-1], out.shape[-1])


# -- TorchRL actors, for the losses of torchrl_loss.py ---------------------------------------


def mlp(in_features: int, out_features: int, hidden: Sequence[int], device) -> MLP:
    return MLP(
        in_features=in_features,
        out_features=out_features,
        num_cells=list(hidden),
        activation_class=nn.ReLU,
        device=device,
    )


class ClampedGaussianHead(nn.Module):
    def forward(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return gaussian_head(out)


def tanh_gaussian_actor(env, hidden_sizes: Sequence[int], device) -> ProbabilisticActor:
    """Tanh-squashed Gaussian policy mapped onto the env's action bounds (SAC, REDQ)."""
    net = mlp(obs_dim(env), 2 * act_dim(env), hidden_sizes, device)
    net = nn.Sequential(net, ClampedGaussianHead())
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    low, high = action_bounds(env, device)
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=env.action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": low, "high": high},
        return_log_prob=False,
    )


def bounded_deterministic_actor(
    env, hidden_sizes: Sequence[int], device, max_val: float = 1.0
) -> TensorDictSequential:
    """a = mid + max_val * half * tanh(MLP(s)) (TD3, DDPG): ``max_val * tanh(x)``
    on the env's action bounds (max_val = 1 spans them; below 1 it caps each move)."""
    if not 0 < max_val <= 1:
        raise ValueError(f"max_val must be in (0, 1], got {max_val}")
    low, high = action_bounds(env, device)
    mid, half = (high + low) / 2, max_val * (high - low) / 2
    net = TensorDictModule(
        mlp(obs_dim(env), act_dim(env), hidden_sizes, device),
        in_keys=["observation"],
        out_keys=["action_preactivation"],
    )
    squash_ = TanhModule(["action_preactivation"], ["action"], low=mid - half, high=mid + half)
    return TensorDictSequential(net, squash_)


def gaussian_exploration(actor, env, device, sigma: float) -> TensorDictSequential:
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
