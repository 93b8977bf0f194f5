"""flatten_: parameters become views of one buffer; autograd, Adam and load_state_dict
still reach them."""

import torch
from torch import nn

from sacrl.algos.flat import flatten_


def net():
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(3, 5), nn.ReLU(), nn.Linear(5, 2))


def test_values_kept_and_params_are_views():
    m = net()
    before = [p.detach().clone() for p in m.parameters()]
    flat = flatten_(m.parameters())
    assert flat.numel() == sum(p.numel() for p in before)
    for p, b in zip(m.parameters(), before, strict=True):
        assert torch.equal(p, b)
        assert p.untyped_storage().data_ptr() == flat.untyped_storage().data_ptr()
        assert p.grad.untyped_storage().data_ptr() == flat.grad.untyped_storage().data_ptr()


def test_training_on_the_flat_buffer_equals_training_the_module():
    """Adam on the one flat tensor gives the same parameters as Adam on the module's own."""
    ref, flat_net = net(), net()
    flat = flatten_(flat_net.parameters())
    opt_ref = torch.optim.Adam(ref.parameters(), lr=1e-2)
    opt_flat = torch.optim.Adam([flat], lr=1e-2)
    x = torch.randn(7, 3)
    for _ in range(3):
        opt_ref.zero_grad()
        ref(x).pow(2).sum().backward()
        opt_ref.step()
        flat.grad.zero_()
        flat_net(x).pow(2).sum().backward()
        opt_flat.step()
    for a, b in zip(ref.parameters(), flat_net.parameters(), strict=True):
        torch.testing.assert_close(a, b)
        torch.testing.assert_close(a.grad, b.grad)


def test_load_state_dict_writes_into_the_buffer():
    m = net()
    flat = flatten_(m.parameters())
    m.load_state_dict({k: torch.zeros_like(v) for k, v in m.state_dict().items()})
    assert flat.abs().sum() == 0
