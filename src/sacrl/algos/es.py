"""OpenAI-ES (Salimans et al. 2017, arXiv 1703.03864): the search distribution and its update.

The mean parameters theta of an MLP policy are perturbed by ``sigma * eps`` per member; a
generation's returns are shaped (centred ranks in [-0.5, 0.5] by default), turned into the
gradient estimate of Algorithm 1, ``g = 1 / (n sigma) sum_i F_i eps_i`` (with mirrored pairs
``eps, -eps`` it is ``1 / (n sigma) sum_j (F_j+ - F_j-) eps_j``), weight decay is added
(``- l2 * theta``) and Adam or plain SGD takes an ascent step. Observations are normalised
by running statistics of every state the population saw (clipped at 5 std as in the paper);
evaluation reads them but never updates them.

Nothing here touches an env: ``ask`` describes a generation by seeds (the noise of member i
is regenerated anywhere from ``(seed, generation, index)``, so workers need only theta and
seeds, as the paper's did) and ``tell`` takes the returns back. The rollouts live in
``sacrl.loops.evolution.population``; the loop in ``sacrl.loops.evolution``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torch import nn

OBS_CLIP = 5.0  # normalised observations are clipped to +-5 (Salimans et al., Sec. 2.2)
VAR_FLOOR = 1e-2  # the paper's code floors the observation variance at 1e-2
FITNESS = ("centred_rank", "zscore", "raw")
OPTIMIZERS = ("adam", "sgd")
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0)}
# Keys of conf/algo/es.yaml that the loop reads (cfg.algo.<key>), not the method.
LOOP_KEYS = ("loop", "backend", "workers", "ray_address", "lockstep_members")


# -- fitness shaping and the gradient estimate ----------------------------------------------
def centred_ranks(x: np.ndarray) -> np.ndarray:
    """Ranks scaled to [-0.5, 0.5]: the lowest return gets -0.5, the highest +0.5."""
    ranks = np.empty(len(x), dtype=np.float64)
    ranks[np.argsort(x, kind="stable")] = np.arange(len(x))
    return ranks / max(len(x) - 1, 1) - 0.5


def shape_fitness(returns: np.ndarray, how: str) -> np.ndarray:
    returns = np.asarray(returns, dtype=np.float64)
    if how == "centred_rank":
        return centred_ranks(returns)
    if how == "zscore":  # (f - mean) / std, as the stairs study's code
        return (returns - returns.mean()) / (returns.std() + 1e-8)
    if how == "raw":
        return returns
    raise ValueError(f"fitness must be one of {FITNESS}, got {how!r}")


def estimate_gradient(
    shaped: np.ndarray, noise: np.ndarray, sigma: float, mirrored: bool
) -> np.ndarray:
    """Algorithm 1's estimate of grad E[F(theta + sigma eps)]. ``noise`` holds one row per
    noise vector: one per pair (members 2j, 2j+1 = +eps_j, -eps_j) when ``mirrored``."""
    n = len(shaped)
    weights = shaped[0::2] - shaped[1::2] if mirrored else shaped
    return (weights @ noise.astype(np.float64)) / (n * sigma)


def noise_vector(seed: int, generation: int, k: int, dim: int) -> np.ndarray:
    """Noise vector k of a generation, the same in every process that asks."""
    return np.random.default_rng([seed, generation, k]).standard_normal(dim, dtype=np.float32)


def env_seed(seed: int, generation: int, k: int) -> int:
    """Start state of noise vector k's episodes (a mirrored pair shares it)."""
    return int(np.random.default_rng([seed, generation, k, 1]).integers(2**31 - 1))


@dataclass(frozen=True)
class Generation:
    """Everything a worker needs to roll out members of one generation."""

    theta: np.ndarray
    sigma: float
    obs_mean: np.ndarray
    obs_std: np.ndarray
    seed: int
    generation: int
    size: int
    mirrored: bool

    def member(self, i: int) -> tuple[int, float]:
        """(noise index, sign) of member i."""
        return (i // 2, 1.0 - 2.0 * (i % 2)) if self.mirrored else (i, 1.0)

    def params(self, i: int) -> np.ndarray:
        k, sign = self.member(i)
        eps = noise_vector(self.seed, self.generation, k, self.theta.size)
        return self.theta + np.float32(sign * self.sigma) * eps

    def env_seed(self, i: int) -> int:
        return env_seed(self.seed, self.generation, self.member(i)[0])


# -- the policy -----------------------------------------------------------------------------
@dataclass(frozen=True)
class PolicySpec:
    """An MLP, obs -> hidden (activation) -> tanh scaled to the action bounds, whose parameters
    are one flat vector: per layer W (in x out, row-major) then b."""

    obs_dim: int
    act_low: tuple[float, ...]
    act_high: tuple[float, ...]
    hidden_sizes: tuple[int, ...] = (40, 40)
    activation: str = "tanh"

    @property
    def sizes(self) -> list[int]:
        return [self.obs_dim, *self.hidden_sizes, len(self.act_low)]

    @property
    def dim(self) -> int:
        s = self.sizes
        return sum(a * b + b for a, b in zip(s[:-1], s[1:], strict=True))

    def init(self, rng: np.random.Generator) -> np.ndarray:
        """U(-1/sqrt(in), 1/sqrt(in)) weights and zero biases."""
        parts = []
        for a, b in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            parts += [rng.uniform(-1, 1, a * b) / np.sqrt(a), np.zeros(b)]
        return np.concatenate(parts).astype(np.float32)

    def layers(self, params: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(W [..., in, out], b [..., out]) views into ``params`` [..., dim]."""
        out, off = [], 0
        lead = params.shape[:-1]
        for a, b in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            w = params[..., off : off + a * b].reshape(*lead, a, b)
            out.append((w, params[..., off + a * b : off + a * b + b]))
            off += a * b + b
        return out

    def act(self, layers, x: np.ndarray) -> np.ndarray:
        """Actions of B members at once: ``layers`` from ``layers(params [B, dim])``, x [B, obs]."""
        h = x[:, None, :]
        for j, (w, b) in enumerate(layers):
            h = np.matmul(h, w) + b[:, None, :]
            if j < len(layers) - 1:
                h = ACTIVATIONS[self.activation](h)
        low, high = np.asarray(self.act_low), np.asarray(self.act_high)
        return low + (np.tanh(h[:, 0, :].astype(np.float64)) + 1.0) * 0.5 * (high - low)


def normalise(obs: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    return np.clip((obs - mean) / std, -OBS_CLIP, OBS_CLIP).astype(np.float32)


class MeanPolicy(nn.Module):
    """The mean policy in torch for ``evaluate``; shares memory with the ES arrays, so it is
    always the current theta and the frozen observation statistics."""

    def __init__(self, spec: PolicySpec, theta: np.ndarray, mean: np.ndarray, std: np.ndarray):
        super().__init__()
        self.spec = spec
        self.theta, self.mean, self.std = (torch.from_numpy(a) for a in (theta, mean, std))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = ((obs.float() - self.mean) / self.std).clamp(-OBS_CLIP, OBS_CLIP)
        layers = self.spec.layers(self.theta)
        for j, (w, b) in enumerate(layers):
            x = x @ w + b
            if j < len(layers) - 1:
                x = torch.tanh(x) if self.spec.activation == "tanh" else torch.relu(x)
        low, high = torch.tensor(self.spec.act_low), torch.tensor(self.spec.act_high)
        return (low + (torch.tanh(x.double()) + 1.0) * 0.5 * (high - low)).float()


# -- observation statistics and the optimisers ----------------------------------------------
class ObsStats:
    """Running sum, sum of squares and count of observations (float64)."""

    def __init__(self, dim: int):
        self.sum, self.sumsq, self.count = np.zeros(dim), np.zeros(dim), 0.0

    def add(self, s: np.ndarray, sq: np.ndarray, count: float) -> None:
        self.sum += s
        self.sumsq += sq
        self.count += float(count)

    def mean_std(self) -> tuple[np.ndarray, np.ndarray]:
        if self.count == 0:
            return np.zeros_like(self.sum), np.ones_like(self.sum)
        mean = self.sum / self.count
        var = np.maximum(self.sumsq / self.count - mean**2, VAR_FLOOR)
        return mean, np.sqrt(var)


class Adam:
    """Adam as an ascent step on a numpy gradient (Kingma & Ba 2015, Algorithm 1)."""

    def __init__(self, dim: int, lr: float, beta1=0.9, beta2=0.999, eps=1e-8):
        self.lr, self.beta1, self.beta2, self.eps = lr, beta1, beta2, eps
        self.m, self.v, self.t = np.zeros(dim), np.zeros(dim), 0

    def step(self, g: np.ndarray) -> np.ndarray:
        self.t += 1
        self.m = self.beta1 * self.m + (1 - self.beta1) * g
        self.v = self.beta2 * self.v + (1 - self.beta2) * g * g
        m_hat = self.m / (1 - self.beta1**self.t)
        v_hat = self.v / (1 - self.beta2**self.t)
        return self.lr * m_hat / (np.sqrt(v_hat) + self.eps)

    def state(self) -> dict:
        return {"m": self.m.copy(), "v": self.v.copy(), "t": self.t}

    def load(self, state: dict) -> None:
        self.m, self.v, self.t = np.array(state["m"]), np.array(state["v"]), int(state["t"])


class SGD:
    """Plain gradient ascent, optionally with momentum (Salimans et al.'s code: 0.9)."""

    def __init__(self, dim: int, lr: float, momentum: float = 0.0):
        self.lr, self.momentum = lr, momentum
        self.v = np.zeros(dim)

    def step(self, g: np.ndarray) -> np.ndarray:
        self.v = self.momentum * self.v + g
        return self.lr * self.v

    def state(self) -> dict:
        return {"v": self.v.copy()}

    def load(self, state: dict) -> None:
        self.v = np.array(state["v"])


# -- the method -----------------------------------------------------------------------------
class ES:
    """OpenAI-ES: ``ask()`` a generation, roll it out elsewhere, ``tell()`` the returns."""

    def __init__(
        self,
        spec: PolicySpec,
        *,
        population: int = 256,
        sigma: float = 0.02,
        sigma_decay: float = 1.0,
        sigma_decay_every: int = 1,
        sigma_min: float = 0.0,
        mirrored: bool = True,
        fitness: str = "centred_rank",
        optimizer: str = "adam",
        lr: float = 0.01,
        momentum: float = 0.0,
        weight_decay: float = 0.005,
        obs_norm: bool = True,
        seed: int = 0,
    ):
        if mirrored and population % 2:
            raise ValueError(f"population={population} must be even with mirrored noise")
        if optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {optimizer!r}")
        self.spec, self.population, self.mirrored = spec, int(population), bool(mirrored)
        self.sigma, self.sigma_decay, self.sigma_decay_every = sigma, sigma_decay, sigma_decay_every
        self.sigma_min, self.fitness, self.weight_decay = sigma_min, fitness, weight_decay
        self.obs_norm, self.seed, self.generation = bool(obs_norm), int(seed), 0
        self.theta = spec.init(np.random.default_rng([self.seed, 2**31]))
        dim = self.theta.size
        self.opt = Adam(dim, lr) if optimizer == "adam" else SGD(dim, lr, momentum)
        self.stats = ObsStats(spec.obs_dim)
        self.obs_mean = np.zeros(spec.obs_dim, dtype=np.float32)
        self.obs_std = np.ones(spec.obs_dim, dtype=np.float32)
        module = MeanPolicy(spec, self.theta, self.obs_mean, self.obs_std)
        self.policy = TensorDictModule(module, in_keys=["observation"], out_keys=["action"])

    def ask(self) -> Generation:
        return Generation(
            self.theta.copy(), float(self.sigma), self.obs_mean.copy(), self.obs_std.copy(),
            self.seed, self.generation, self.population, self.mirrored,
        )  # fmt: skip

    def noise(self, gen: Generation) -> np.ndarray:
        n_noise = gen.size // 2 if gen.mirrored else gen.size
        return np.stack(
            [noise_vector(gen.seed, gen.generation, k, gen.theta.size) for k in range(n_noise)]
        )

    def tell(self, gen: Generation, returns: np.ndarray, obs_sum=None, obs_sumsq=None, count=0):
        """One update from the members' returns (member order); then fold in the observation
        statistics of this generation's rollouts and, on schedule, decay sigma."""
        shaped = shape_fitness(returns, self.fitness)
        grad = estimate_gradient(shaped, self.noise(gen), gen.sigma, gen.mirrored)
        grad = grad - self.weight_decay * gen.theta.astype(np.float64)
        step = self.opt.step(grad)
        np.copyto(self.theta, (gen.theta + step).astype(np.float32))
        if self.obs_norm and obs_sum is not None:
            self.stats.add(obs_sum, obs_sumsq, count)
            mean, std = self.stats.mean_std()
            np.copyto(self.obs_mean, mean.astype(np.float32))
            np.copyto(self.obs_std, std.astype(np.float32))
        self.generation += 1
        if self.generation % self.sigma_decay_every == 0:
            self.sigma = max(self.sigma * self.sigma_decay, self.sigma_min)
        returns = np.asarray(returns, dtype=np.float64)
        return {
            "fitness_mean": float(returns.mean()),
            "fitness_max": float(returns.max()),
            "fitness_min": float(returns.min()),
            "fitness_std": float(returns.std()),
            "sigma": gen.sigma,
            "grad_norm": float(np.linalg.norm(grad)),
            "update_norm": float(np.linalg.norm(step)),
        }

    def state_dict(self) -> dict:
        return {
            "theta": torch.from_numpy(self.theta.copy()),
            "opt": self.opt.state(),
            "obs_stats": {
                "sum": self.stats.sum.copy(),
                "sumsq": self.stats.sumsq.copy(),
                "count": self.stats.count,
            },  # fmt: skip
            "sigma": self.sigma,
            "generation": self.generation,
        }

    def load_state_dict(self, state: dict) -> None:
        theta = np.asarray(state["theta"], dtype=np.float32)
        if theta.shape != self.theta.shape:
            raise ValueError(f"size mismatch: theta {theta.shape} vs {self.theta.shape}")
        np.copyto(self.theta, theta)
        self.opt.load(state["opt"])
        s = state["obs_stats"]
        self.stats.sum, self.stats.sumsq = np.array(s["sum"]), np.array(s["sumsq"])
        self.stats.count = float(s["count"])
        mean, std = self.stats.mean_std()
        np.copyto(self.obs_mean, mean.astype(np.float32))
        np.copyto(self.obs_std, std.astype(np.float32))
        self.sigma, self.generation = float(state["sigma"]), int(state["generation"])


def policy_spec(env, hidden_sizes: Sequence[int], activation: str) -> PolicySpec:
    """Shapes and action bounds from a TorchRL env's specs."""
    space = env.action_spec.space
    return PolicySpec(
        obs_dim=int(env.observation_spec["observation"].shape[-1]),
        act_low=tuple(float(v) for v in space.low.flatten()),
        act_high=tuple(float(v) for v in space.high.flatten()),
        hidden_sizes=tuple(int(h) for h in hidden_sizes),
        activation=activation,
    )


def make_es(
    env, device="cpu", *, hidden_sizes=(40, 40), activation="tanh", seed=0, **settings
) -> ES:
    """ES for ``env`` (a TorchRL env: shapes only). ``device`` is accepted for the common
    factory signature; ES runs on the CPU. Loop settings (``LOOP_KEYS``) are ignored here."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {list(ACTIVATIONS)}, got {activation!r}")
    method = {k: v for k, v in settings.items() if k not in LOOP_KEYS}
    return ES(policy_spec(env, hidden_sizes, activation), seed=seed, **method)
