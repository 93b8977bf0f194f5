"""A batch's physics spread over threads (``envs.batched.each_env``): every env stepped
once, the same numbers as on one thread."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from sacrl.envs import batched
from sacrl.envs.ant import AntLegsEnv


@pytest.mark.parametrize("threads", [1, 2, 3, 4])
@pytest.mark.parametrize("n", [0, 1, 2, 5, 7])
def test_each_env_steps_every_env_once(n, threads, physics_threads):
    physics_threads(threads)
    calls, lock, seen = [], threading.Lock(), set()

    def step(i: int) -> None:
        with lock:
            calls.append(i)
            seen.add(threading.get_ident())

    batched.each_env(n, step)
    assert sorted(calls) == list(range(n))
    caller = threading.get_ident()
    if min(threads, n) < 2:  # on the calling thread alone
        assert seen <= {caller}
    else:  # the caller takes the first part, the pool's threads the others
        assert caller in seen and len(seen) >= 2


def test_bad_thread_count_is_refused():
    with pytest.raises(ValueError, match="physics threads"):
        batched.set_physics_threads(0)


def _ants(disabled: int) -> list[AntLegsEnv]:
    envs = [AntLegsEnv(disabled_legs=[1] if k == disabled else ()) for k in range(6)]
    for k, env in enumerate(envs):
        env.reset(seed=k)
    return envs


def test_ant_batch_on_threads_is_bit_for_bit_one_thread(physics_threads):
    """Six Ants (one with leg 1 disabled) stepped side by side on 3 threads give, row for
    row and bit for bit, what one thread gives, over 60 steps with falls and resets."""
    one, many = _ants(disabled=2), _ants(disabled=2)
    rng = np.random.default_rng(0)
    for t in range(60):
        actions = rng.uniform(-1, 1, (6, 8))
        physics_threads(1)
        want = AntLegsEnv.step_many(one, actions)
        physics_threads(3)
        got = AntLegsEnv.step_many(many, actions)
        for a, b in zip(got[:3], want[:3], strict=True):
            np.testing.assert_array_equal(a, b)
        assert got[3].keys() == want[3].keys()
        for key in want[3]:
            np.testing.assert_array_equal(got[3][key], want[3][key])
        for i in np.flatnonzero(want[2]):  # a fallen ant starts again, the same in both
            one[i].reset(seed=100 + t)
            many[i].reset(seed=100 + t)
    for a, b in zip(one, many, strict=True):
        np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
