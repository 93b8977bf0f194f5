"""stack.py: parameters as views of one flat buffer (autograd, Adam and a seed's state reach
them); a stacked MLP of one member is nn.Linear's bit for bit; the member forward is the
stacked forward's row."""

import pytest
import torch
from torch import nn

from sacrl.algos.policies import mlp
from sacrl.algos.stack import Flat, Member, StackedMLP

SIZES = [3, 5, 2]


def test_flat_params_and_grads_are_views_of_two_buffers():
    w, b = torch.randn(4, 5, 3), torch.randn(4, 1, 5)
    flat = Flat({"w": w, "b": b}, 2, {"w": (2, 5, 3), "b": (2, 1, 5)}, grad=True)
    assert flat.data.numel() == w.numel() + b.numel()
    for p, want in zip(flat.tensors, (w, b), strict=True):
        assert isinstance(p, nn.Parameter) and torch.equal(p, want)
        assert p.untyped_storage().data_ptr() == flat.data.untyped_storage().data_ptr()
        assert p.grad.untyped_storage().data_ptr() == flat.data.grad.untyped_storage().data_ptr()
    flat.data.zero_()
    assert not flat.tensors[0].abs().sum()


def test_training_the_flat_buffer_equals_training_the_module():
    """One Adam on the flat buffer gives the parameters Adam on nn.Linear's own gives: the
    stack of one member is initialised and run as the module, bit for bit, and trains as it
    (up to the order of the bias gradient's sum, which may differ at tiny sizes)."""
    torch.manual_seed(0)
    ref = mlp(10, 4, [32, 32], "cpu")  # Reacher's actor (MKL may differ at tinier sizes)
    torch.manual_seed(0)
    stack = StackedMLP(1, [10, 32, 32, 4], "cpu")
    assert torch.equal(stack.flat.data, torch.cat([p.flatten() for p in ref.parameters()]))
    opt_ref = torch.optim.Adam(ref.parameters(), lr=1e-2, fused=True)
    opt_flat = torch.optim.Adam([stack.flat.data], lr=1e-2, fused=True)
    x = torch.randn(32, 10)
    assert torch.equal(stack(x[None])[0], ref(x)) and torch.equal(Member(stack, 0)(x), ref(x))
    for _ in range(3):
        opt_ref.zero_grad()
        ref(x).pow(2).sum().backward()
        opt_ref.step()
        stack.flat.data.grad.zero_()
        stack(x[None]).pow(2).sum().backward()
        opt_flat.step()
    torch.testing.assert_close(stack.flat.data, torch.cat([p.flatten() for p in ref.parameters()]))


def test_a_seeds_state_is_a_lone_modules_state_dict():
    torch.manual_seed(0)
    stack = StackedMLP(3, SIZES, "cpu", prefix="0.")
    lone = nn.Sequential(mlp(3, 2, [5], "cpu"))
    state = stack.flat.seed_state(1)
    lone.load_state_dict(state)  # same keys and shapes
    x = torch.randn(4, 3)
    torch.testing.assert_close(lone(x), stack(x.expand(3, 4, 3))[1])
    moments = torch.randn_like(stack.flat.data)
    lone_flat = stack.flat.seed_flat(moments, 1)  # a lone flat buffer's layout
    parts = [p.flatten() for p in stack.flat.seed_parts(moments, 1)]
    assert torch.equal(lone_flat, torch.cat(parts))
    other = torch.zeros_like(moments)
    stack.flat.load_seed_flat(other, 1, lone_flat)
    assert torch.equal(stack.flat.seed_flat(other, 1), lone_flat)
    assert not stack.flat.seed_flat(other, 0).abs().sum()  # seed 0 untouched
    stack.flat.load_seed_state(2, {k: torch.zeros_like(v) for k, v in state.items()})
    assert not stack(x.expand(3, 4, 3))[2].abs().sum()  # written into the buffer: seed 2 off
    assert stack(x.expand(3, 4, 3))[1].abs().sum() > 0
    state["0.2.bias"] = torch.zeros(3)
    with pytest.raises(RuntimeError, match="size mismatch for 0.2.bias"):
        stack.flat.load_seed_state(0, state)


def test_twin_stack_rows_are_each_seeds_twins():
    """Member j of seed k is row 2k + j: the twin output and the member forward agree."""
    torch.manual_seed(0)
    q = StackedMLP(3, SIZES, "cpu", twins=2, lone="stack")
    x = torch.randn(3, 4, 3)
    out = q(x)
    assert out.shape == (3, 2, 4, 2)
    for k in range(3):
        for j in range(2):
            torch.testing.assert_close(out[k, j], Member(q, 2 * k + j)(x[k]))
        torch.testing.assert_close(q(x, twin=1)[k], out[k, 1])
    assert q.flat.seed_state(2)["weights.0"].shape == (2, 5, 3)
    target = q.target()
    assert torch.equal(target.flat.data, q.flat.data) and target.flat.data.grad is None
