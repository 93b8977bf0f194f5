"""base.adam_step: the fused kernel called as torch's Adam(fused=True).step calls it, so
the same parameters, moments and step count, from a fresh state and from a loaded one."""

import copy

import torch

from sacrl.algos.base import adam_step


def buffers(seed: int) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(n, generator=g).requires_grad_() for n in (300, 7, 1)]


def adam(params: list[torch.Tensor]) -> torch.optim.Adam:
    lrs = (3e-4, 1e-3, 5e-2)  # a group's own lr, as actor_lr, critic_lr and alpha_lr give
    groups = [{"params": [p], "lr": lr} for p, lr in zip(params, lrs, strict=True)]
    return torch.optim.Adam(groups, fused=True, eps=1e-6, betas=(0.8, 0.95))


def train(params, opt, step, steps: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        for p in params:
            p.grad = torch.randn(p.shape, generator=g)
        step(opt)


def assert_same(a_params, a_opt, b_params, b_opt) -> None:
    for pa, pb in zip(a_params, b_params, strict=True):
        assert torch.equal(pa, pb)
        sa, sb = a_opt.state[pa], b_opt.state[pb]
        assert sa.keys() == sb.keys() == {"step", "exp_avg", "exp_avg_sq"}
        for key in sa:
            assert sa[key].dtype == sb[key].dtype and torch.equal(sa[key], sb[key]), key


def test_adam_step_is_adams_own_step_bit_for_bit():
    ref, mine = buffers(0), buffers(0)
    ref_opt, my_opt = adam(ref), adam(mine)
    train(ref, ref_opt, torch.optim.Adam.step, 5, seed=1)
    train(mine, my_opt, adam_step, 5, seed=1)
    assert not torch.equal(ref[0], buffers(0)[0])  # it trained
    assert_same(ref, ref_opt, mine, my_opt)


def test_adam_step_goes_on_from_a_loaded_state():
    """A checkpoint written by either one continues the same under the other."""
    ref = buffers(0)
    ref_opt = adam(ref)
    train(ref, ref_opt, torch.optim.Adam.step, 3, seed=2)
    saved = copy.deepcopy((ref_opt.state_dict(), [p.detach().clone() for p in ref]))
    mine = [p.detach().clone().requires_grad_() for p in saved[1]]
    my_opt = adam(mine)
    my_opt.load_state_dict(saved[0])
    train(ref, ref_opt, torch.optim.Adam.step, 4, seed=3)
    train(mine, my_opt, adam_step, 4, seed=3)
    assert_same(ref, ref_opt, mine, my_opt)
