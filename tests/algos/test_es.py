"""OpenAI-ES, the method alone: fitness shaping, mirrored noise, the gradient estimate and
the update against Salimans et al. (2017) Algorithm 1, and the policy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sacrl.algos.es import (
    ES,
    Generation,
    PolicySpec,
    centred_ranks,
    estimate_gradient,
    noise_vector,
    normalise,
)

SPEC = PolicySpec(obs_dim=3, act_low=(-1.0, -2.0), act_high=(1.0, 0.5), hidden_sizes=(5, 4))


def test_centred_ranks_exact():
    ranks = centred_ranks(np.array([3.0, -1.0, 10.0, 0.0]))
    np.testing.assert_array_equal(ranks, np.array([2, 0, 3, 1]) / 3 - 0.5)
    assert ranks.min() == -0.5 and ranks.max() == 0.5 and abs(ranks.sum()) < 1e-15


def test_mirrored_members_share_one_noise_vector_with_opposite_signs():
    theta = np.random.default_rng(0).standard_normal(SPEC.dim).astype(np.float32)
    gen = Generation(
        theta, 0.1, np.zeros(3), np.ones(3), seed=7, generation=4, size=6, mirrored=True
    )
    for j in range(3):
        eps = noise_vector(7, 4, j, SPEC.dim)
        assert gen.member(2 * j) == (j, 1.0) and gen.member(2 * j + 1) == (j, -1.0)
        np.testing.assert_array_equal(gen.params(2 * j), theta + np.float32(0.1) * eps)
        np.testing.assert_array_equal(gen.params(2 * j + 1), theta + np.float32(-0.1) * eps)
        assert gen.env_seed(2 * j) == gen.env_seed(2 * j + 1)  # same start state in a pair
    assert not np.array_equal(noise_vector(7, 4, 0, SPEC.dim), noise_vector(7, 4, 1, SPEC.dim))
    assert not np.array_equal(noise_vector(7, 4, 0, SPEC.dim), noise_vector(7, 5, 0, SPEC.dim))
    plain = Generation(theta, 0.1, np.zeros(3), np.ones(3), 7, 4, size=5, mirrored=False)
    assert [plain.member(i) for i in range(3)] == [(0, 1.0), (1, 1.0), (2, 1.0)]


def test_gradient_estimate_of_a_linear_objective_is_its_gradient():
    """F(theta) = a . theta: the mirrored estimate 1/(n sigma) sum_j (F_j+ - F_j-) eps_j is
    (2/n) sum_j eps_j eps_j^T a, whose mean is a (Algorithm 1 with antithetic pairs)."""
    rng = np.random.default_rng(1)
    a, theta, sigma, pairs = np.array([1.0, -2.0, 0.5, 0.0]), rng.standard_normal(4), 0.05, 4000
    eps = rng.standard_normal((pairs, 4))
    returns = np.empty(2 * pairs)
    returns[0::2], returns[1::2] = (theta + sigma * eps) @ a, (theta - sigma * eps) @ a
    g = estimate_gradient(returns, eps, sigma, mirrored=True)
    by_formula = sum((returns[2 * j] - returns[2 * j + 1]) * eps[j] for j in range(pairs))
    np.testing.assert_allclose(g, by_formula / (2 * pairs * sigma), rtol=1e-10)
    np.testing.assert_allclose(g, a, atol=0.1)  # std of each entry is about |a| / sqrt(pairs)
    plain = estimate_gradient(returns[0::2], eps, sigma, mirrored=False)  # F_i eps_i / (n sigma)
    np.testing.assert_allclose(plain, (returns[0::2] @ eps) / (pairs * sigma), rtol=1e-10)


def test_centred_rank_estimate_points_uphill():
    """On -|theta - target|^2 the shaped estimate has lost its scale but not its direction."""
    rng = np.random.default_rng(2)
    theta, target, sigma = np.zeros(6), rng.standard_normal(6), 0.1
    eps = rng.standard_normal((500, 6))
    members = np.repeat(theta[None], 1000, 0)
    members[0::2] += sigma * eps
    members[1::2] -= sigma * eps
    returns = -((members - target) ** 2).sum(1)
    g = estimate_gradient(centred_ranks(returns), eps, sigma, mirrored=True)
    true = -2 * (theta - target)
    assert g @ true / (np.linalg.norm(g) * np.linalg.norm(true)) > 0.95


def _es(**kw) -> ES:
    return ES(SPEC, **{"population": 8, "sigma": 0.1, "seed": 3, **kw})


def test_sgd_step_is_lr_times_the_estimate_minus_weight_decay():
    es = _es(optimizer="sgd", lr=0.5, weight_decay=0.01, fitness="raw")
    gen = es.ask()
    returns = np.arange(8.0) ** 2
    noise = np.stack([noise_vector(3, 0, j, SPEC.dim) for j in range(4)]).astype(np.float64)
    g = ((returns[0::2] - returns[1::2]) @ noise) / (8 * 0.1)
    g -= 0.01 * gen.theta.astype(np.float64)
    stats = es.tell(gen, returns)
    np.testing.assert_allclose(es.theta, gen.theta + 0.5 * g, rtol=1e-5, atol=1e-6)
    assert stats["update_norm"] == pytest.approx(np.linalg.norm(0.5 * g), rel=1e-9)
    assert stats["fitness_max"] == 49.0 and stats["fitness_mean"] == returns.mean()


def test_weight_decay_alone_shrinks_theta():
    es = _es(optimizer="sgd", lr=0.1, weight_decay=0.5, fitness="raw")
    gen = es.ask()
    es.tell(gen, np.zeros(8))
    np.testing.assert_allclose(es.theta, gen.theta * (1 - 0.1 * 0.5), rtol=1e-6)


def test_adam_first_step_has_size_lr_per_coordinate():
    es = _es(optimizer="adam", lr=0.01, weight_decay=0.0)
    gen = es.ask()
    es.tell(gen, np.random.default_rng(0).standard_normal(8))
    np.testing.assert_allclose(np.abs(es.theta - gen.theta), 0.01, rtol=1e-3)


def test_sigma_decays_on_schedule_and_stops_at_its_floor():
    es = _es(sigma_decay=0.5, sigma_decay_every=2, sigma_min=0.03)
    sigmas = []
    for _ in range(6):
        gen = es.ask()
        sigmas.append(gen.sigma)
        es.tell(gen, np.zeros(8))
    assert sigmas == [0.1, 0.1, 0.05, 0.05, 0.03, 0.03]


def test_observation_statistics_change_only_in_tell():
    es = _es()
    obs = torch.tensor([[1.0, 2.0, 3.0]])
    before = es.policy.module(obs)
    gen = es.ask()
    es.tell(gen, np.zeros(8), np.array([10.0, 0.0, -5.0]), np.array([60.0, 1.0, 30.0]), 5)
    np.testing.assert_allclose(es.obs_mean, [2.0, 0.0, -1.0])
    np.testing.assert_allclose(es.obs_std, np.sqrt([8.0, 0.2, 5.0]), rtol=1e-6)
    assert not torch.equal(es.policy.module(obs), before)  # the policy reads the new stats


def test_torch_mean_policy_matches_the_batched_numpy_forward():
    es = _es()
    es.tell(es.ask(), np.arange(8.0), np.ones(3) * 4, np.ones(3) * 20, 2)
    obs = np.random.default_rng(4).standard_normal((6, 3)).astype(np.float32) * 3
    params = np.repeat(es.theta[None], 6, 0)
    ours = SPEC.act(SPEC.layers(params), normalise(obs, es.obs_mean, es.obs_std))
    torch_out = es.policy.module(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(torch_out, ours, rtol=1e-5, atol=1e-6)
    low, high = np.array(SPEC.act_low), np.array(SPEC.act_high)
    assert ((ours >= low) & (ours <= high)).all()


def test_state_dict_round_trip_continues_identically():
    a, b = _es(), _es()  # the run's seed stays the config's, not the checkpoint's
    for _ in range(2):
        a.tell(a.ask(), np.arange(8.0), np.ones(3), np.ones(3) * 2, 4)
    b.load_state_dict(a.state_dict())
    ga, gb = a.ask(), b.ask()
    np.testing.assert_array_equal(ga.params(5), gb.params(5))
    a.tell(ga, np.arange(8.0)[::-1])
    b.tell(gb, np.arange(8.0)[::-1])
    np.testing.assert_array_equal(a.theta, b.theta)


def test_odd_population_with_mirrored_noise_is_refused():
    with pytest.raises(ValueError, match="even"):
        ES(SPEC, population=5, mirrored=True)
