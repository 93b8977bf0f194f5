"""Parameters packed into one contiguous buffer, so optimiser work is one kernel per group.

A SAC update on small networks spends a noticeable share of its time in per-tensor Python
work: Adam's grouping of a dozen tensors, a dozen ``zero_`` calls, a dozen ``lerp_`` calls
for the targets. ``flatten_`` moves a list of parameters into one buffer (each parameter
becomes a view of it, with its gradient a view of one gradient buffer), so that work is done
once on the whole buffer. Modules keep their parameters (same objects, same names): their
``state_dict``/``load_state_dict`` and autograd work as before.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch


def flatten_(params: Iterable[torch.nn.Parameter]) -> torch.Tensor:
    """Make ``params`` views of one new flat tensor (values kept) and return it.

    The returned tensor is a leaf whose ``.grad`` is the flat buffer of the parameters'
    gradients; autograd accumulates into those views as long as the gradients are zeroed in
    place (``flat.grad.zero_()``), never set to None.
    """
    params = list(params)
    if not params:
        raise ValueError("flatten_ needs at least one parameter")
    like = params[0]
    n = sum(p.numel() for p in params)
    flat = torch.empty(n, dtype=like.dtype, device=like.device)
    grad = torch.zeros_like(flat)
    offset = 0
    for p in params:
        if p.dtype != like.dtype or p.device != like.device:
            raise ValueError("flatten_ needs parameters of one dtype and device")
        k = p.numel()
        flat[offset : offset + k].copy_(p.detach().reshape(-1))
        p.data = flat[offset : offset + k].view_as(p)
        p.grad = grad[offset : offset + k].view_as(p)
        offset += k
    flat.grad = grad
    return flat
