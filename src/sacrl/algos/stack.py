"""K seeds of a network as one set of tensors: stacked MLPs in flat parameter buffers.

Every network of an algorithm exists once for all K seeds (a lone run is K = 1): member k,
or members 2k and 2k+1 of a twin pair, belongs to seed k. A network's tensors are views of
one flat buffer (``Flat``) and their gradients views of one gradient buffer, so Adam, the
gradient reset and the Polyak step are one kernel per network, whatever K is. Adam's moments
of a buffer are laid out like the buffer, so the same views find seed k's part of values,
gradients and moments alike, in the layout a lone run saves (``seed_flat``).

Weights are stored [n, out, in], as ``nn.Linear`` stores them: MKL's batched matmul with the
transposed view is about twice as fast for the narrow output layer (256 -> 1) as with an
[n, in, out] tensor, and no slower for the others (``bench/results/update_rate.md``). With
one member the forward is ``nn.Linear``'s (``forward``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn


class Flat:
    """Named tensors [K * m, ...] (m members per seed) as views of one buffer ``data``.

    With ``grad`` they are leaf parameters whose gradients are views of ``data.grad``;
    autograd accumulates into those views as long as the gradients are zeroed in place.
    ``lone`` gives each tensor's shape for one seed in a lone run's state; ``bare``: that
    state is the one tensor itself (a temperature), not a dict of named tensors.
    """

    def __init__(self, tensors: dict, seeds: int, lone: dict, grad: bool, bare: bool = False):
        self.names, self.seeds, self.bare = list(tensors), seeds, bare
        self.shapes = [t.shape for t in tensors.values()]
        self.lone_shapes = [torch.Size(lone[name]) for name in self.names]
        self.data = torch.cat([t.detach().reshape(-1) for t in tensors.values()])
        self.tensors = self.views(self.data)
        if grad:
            self.data.grad = torch.zeros_like(self.data)
            grads = self.views(self.data.grad)
            self.tensors = [_leaf(v, g) for v, g in zip(self.tensors, grads, strict=True)]
        numel = sum(s.numel() for s in self.lone_shapes)
        self.lone_flat = self.lone_shapes[0] if bare else torch.Size([numel])

    def views(self, buf: torch.Tensor) -> list[torch.Tensor]:
        """Every tensor's view of ``buf`` (laid out like ``data``: a gradient, a moment)."""
        out, start = [], 0
        for shape in self.shapes:
            out.append(buf[start : start + shape.numel()].view(shape))
            start += shape.numel()
        return out

    def seed_parts(self, buf: torch.Tensor, k: int) -> list[torch.Tensor]:
        """Seed k's part of each tensor of ``buf``, as views in their lone shapes."""
        return [
            v[k * (len(v) // self.seeds) : (k + 1) * (len(v) // self.seeds)].view(shape)
            for v, shape in zip(self.views(buf), self.lone_shapes, strict=True)
        ]

    def seed_state(self, k: int):
        """Seed k's tensors as a lone run saves them (fresh copies)."""
        parts = [p.detach().clone() for p in self.seed_parts(self.data, k)]
        return parts[0] if self.bare else dict(zip(self.names, parts, strict=True))

    def load_seed_state(self, k: int, state) -> None:
        """Set seed k's tensors from a lone run's state (``seed_state``'s format)."""
        given = [state] if self.bare else [state[name] for name in self.names]
        with torch.no_grad():
            mine_all = self.seed_parts(self.data, k)
            for name, mine, theirs in zip(self.names, mine_all, given, strict=True):
                _check_shape(name, mine, theirs)
                mine.copy_(theirs)

    def seed_flat(self, buf: torch.Tensor, k: int) -> torch.Tensor:
        """Seed k's part of ``buf`` in a lone run's flat layout (for Adam's moments)."""
        parts = [p.reshape(-1) for p in self.seed_parts(buf, k)]
        return torch.cat(parts).view(self.lone_flat)

    def load_seed_flat(self, buf: torch.Tensor, k: int, flat: torch.Tensor) -> None:
        """Write ``flat`` (a lone run's layout) into seed k's part of ``buf``."""
        _check_shape("optimizer state", self.data.new_empty(self.lone_flat), flat)
        flat, start = flat.reshape(-1), 0
        for part in self.seed_parts(buf, k):
            part.copy_(flat[start : start + part.numel()].view(part.shape))
            start += part.numel()


def _leaf(value: torch.Tensor, grad: torch.Tensor) -> nn.Parameter:
    p = nn.Parameter(torch.empty(0, device=value.device, dtype=value.dtype))
    p.data, p.grad = value, grad
    return p


def _check_shape(name: str, mine: torch.Tensor, theirs: torch.Tensor) -> None:
    if mine.shape != theirs.shape:
        raise RuntimeError(
            f"size mismatch for {name}: the state has {tuple(theirs.shape)}, "
            f"this algorithm {tuple(mine.shape)}"
        )


class StackedMLP:
    """``seeds`` x ``twins`` ReLU MLPs of one shape in one ``Flat``; member j of seed k is
    row ``k * twins + j``. ``lone`` names seed k's tensors as a lone run saves them:
    ``"linear"`` as an ``nn.Sequential`` of Linear and ReLU (``prefix`` + ``0.weight``,
    ``0.bias``, ``2.weight``, ...), ``"stack"`` as ``weights.i`` and ``biases.i`` with the
    twins leading. Initialised as ``nn.Linear`` is, in its order of draws."""

    def __init__(self, seeds: int, sizes: Sequence[int], device, *, twins: int = 1,
                 lone: str = "linear", prefix: str = "",
                 grad: bool = True):  # fmt: skip
        self.seeds, self.twins = seeds, twins
        kwargs = dict(twins=twins, lone=lone, prefix=prefix)
        self._args = (seeds, sizes, device, kwargs)
        n, weights, biases = seeds * twins, [], []
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
            bound = 1 / math.sqrt(fan_in)
            weights.append(torch.empty(n, fan_out, fan_in, device=device).uniform_(-bound, bound))
            biases.append(torch.empty(n, 1, fan_out, device=device).uniform_(-bound, bound))
        if lone == "linear":
            tensors, shapes = {}, {}
            for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
                w_key, b_key = f"{prefix}{2 * i}.weight", f"{prefix}{2 * i}.bias"
                tensors.update({w_key: w, b_key: b})
                shapes.update({w_key: w.shape[1:], b_key: b.shape[2:]})
        else:
            tensors = {f"weights.{i}": w for i, w in enumerate(weights)}
            tensors.update({f"biases.{i}": b for i, b in enumerate(biases)})
            shapes = {key: (twins, *t.shape[1:]) for key, t in tensors.items()}
        self.flat = Flat(tensors, seeds, shapes, grad)
        by_name = dict(zip(self.flat.names, self.flat.tensors, strict=True))
        self.layers = [(by_name[w], by_name[b]) for w, b in _pairs(list(by_name), lone)]

    def target(self) -> StackedMLP:
        """A copy without gradients (a target network). It draws its own initial values
        before taking these, as a lone run's target network always has."""
        seeds, sizes, device, kwargs = self._args
        copy = StackedMLP(seeds, sizes, device, **kwargs, grad=False)
        copy.flat.data.copy_(self.flat.data)
        return copy

    def __call__(self, x: torch.Tensor, *, detach: bool = False, twin: int | None = None,
                 kept: list | None = None):  # fmt: skip
        """x [K, B, in] -> [K, B, out] (one member a seed, or twin ``twin`` of each pair)
        or [K, twins, B, out]; ``detach``: the weights held fixed (no gradient to them);
        ``kept``: a list that gets each layer's input (``forward_kept``)."""
        layers = self._members(twin)
        if detach:
            layers = [(w.detach(), b.detach()) for w, b in layers]
        if twin is not None or self.twins == 1:
            return forward(layers, x, kept)
        k, *rest = x.shape
        x = x.unsqueeze(1).expand(k, self.twins, *rest).reshape(k * self.twins, *rest)
        out = forward(layers, x, kept)
        return out.view(k, self.twins, *out.shape[1:])

    def forward_kept(self, x: torch.Tensor, twin: int | None = None):
        """``self(x, twin=twin)`` without autograd, with each layer's input kept for
        ``backward_by_hand``: (the output, kept)."""
        kept: list[torch.Tensor] = []
        with torch.no_grad():
            return self(x, twin=twin, kept=kept), kept

    def backward_by_hand(
        self, kept, grad, twin: int | None = None, weights: bool = True, inputs: bool = False
    ):
        """For ``grad``, the gradient of a loss with respect to ``forward_kept``'s output (its
        shape): the members' weight and bias gradients written over the flat gradient
        buffer (``weights``; every member's, so ``twin`` None) and, with ``inputs``, the
        gradient with respect to the input, returned (else None). What ``backward()``
        accumulates into the zeroed buffer, bit for bit (the same kernels on the same
        layouts: ``mm``/``bmm``, the biases' sum over the batch, ReLU's
        ``threshold_backward``), without building and walking a graph (measured in
        docs/performance.md)."""
        lone = kept[0].dim() == 2
        layers = _lone(self._members(twin)) if lone else self._members(twin)
        if weights and twin is not None:
            raise ValueError("backward_by_hand writes every member's gradients: twin=None")
        if weights:
            grads = _lone(self.layers_grad()) if lone else self.layers_grad()
        mm = torch.mm if lone else torch.bmm
        grad = grad[0] if lone else grad.reshape(-1, *grad.shape[-2:])
        with torch.no_grad():
            for i in reversed(range(len(layers))):
                (w, _), h = layers[i], kept[i]
                if weights:
                    g_w, g_b = grads[i]
                    if lone:  # autograd's layout for a transposed mat2 (mm_mat2_backward)
                        torch.mm(grad.mT, h, out=g_w)
                    else:  # baddbmm's: the product in [in, out], then transposed
                        g_w.copy_(torch.bmm(h.mT, grad).mT)
                    torch.sum(grad, -2, keepdim=not lone, out=g_b)
                if i == 0 and not inputs:
                    return None
                grad = mm(grad, w)
                if i:
                    grad = torch.ops.aten.threshold_backward(grad, h, 0)
        return grad.unsqueeze(0) if lone else grad

    def _members(self, twin: int | None) -> list[tuple[torch.Tensor, torch.Tensor]]:
        if twin is None:
            return self.layers
        return [(w[twin :: self.twins], b[twin :: self.twins]) for w, b in self.layers]

    def layers_grad(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Each layer's (weight, bias) gradient: views of the flat gradient buffer."""
        return [(w.grad, b.grad) for w, b in self.layers]


def _lone(layers):
    """One member's layers as ``F.linear`` takes them: weight [out, in], bias [out]."""
    return [(w.squeeze(0), b.view(b.shape[-1])) for w, b in layers]


def _pairs(names: list[str], lone: str) -> list[tuple[str, str]]:
    if lone == "linear":
        return list(zip(names[0::2], names[1::2], strict=True))
    half = len(names) // 2
    return list(zip(names[:half], names[half:], strict=True))


def forward(layers, x: torch.Tensor, kept: list | None = None):
    """The stacked forward: ``layers`` [(weight [n, out, in], bias [n, 1, out])], x [n, B, in].

    One member runs ``nn.Linear``'s kernel (``addmm``): a lone run's actor or V then gives a
    lone ``nn.Linear``'s numbers at every size (MKL picks other kernels for tiny batched
    matmuls), and a member's acting forward is this one too (x [1, in], or [1, B, in]).
    ``kept``: a list that gets each layer's input ([B, in] with one member)."""
    if len(x) == 1:
        return _layers(F.linear, _lone(layers), x[0], kept).unsqueeze(0)
    return _layers(_batched_linear, layers, x, kept)


def _batched_linear(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return torch.baddbmm(b, x, w.transpose(1, 2))


def _rows_linear(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """x [N, 1, in], one member's w [out, in] and b [out]: each row a one-row matmul, all
    of them in one ``baddbmm`` (the weights expanded over the rows, not copied)."""
    n = x.shape[0]
    return torch.baddbmm(b.view(1, 1, -1).expand(n, 1, -1), x, w.t().expand(n, -1, -1))


def _layers(linear, layers, x: torch.Tensor, kept: list | None = None):
    *hidden, (w_out, b_out) = layers
    for w, b in hidden:
        if kept is not None:
            kept.append(x)
        x = torch.relu_(linear(x, w, b))  # in place: the product is not needed again
    if kept is not None:
        kept.append(x)
    return linear(x, w_out, b_out)


class Member(nn.Module):
    """obs [..., in] -> the output of member ``k`` of ``stack``: seed k's network for its
    collector and its evaluation, never for a loss. Its weights are views of the stack's
    buffer, taken once (they follow training, which updates the buffer in place), and its
    forward is ``forward``'s for one member: ``nn.Linear``'s kernels on those views."""

    def __init__(self, stack: StackedMLP, k: int):
        super().__init__()
        self.stack, self.k = stack, k
        self.layers = [(w.detach()[k], b.detach()[k].view(b.shape[-1])) for w, b in stack.layers]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return _layers(F.linear, self.layers, obs)

    def rows(self, obs: torch.Tensor) -> torch.Tensor:
        """obs [N, in] -> [N, out], each row as its own one-row matmul (``_rows_linear``),
        all in one call per layer: a row's numbers do not depend on N (a plain [N, in]
        matmul's do: MKL blocks it otherwise), so the evaluation can step its episodes
        side by side (``sacrl.evaluation``). Not ``forward``'s numbers (a one-row
        ``F.linear`` is a matrix-vector product, summed in another order)."""
        return _layers(_rows_linear, self.layers, obs.unsqueeze(1)).squeeze(1)

    def __getstate__(self) -> dict:
        """Pickled (sent to the evaluation's helper process): a copy of this seed's weights as they
        are now, without the stack of every seed and its gradients."""
        state = dict(self.__dict__)
        state["stack"] = None
        state["layers"] = [(w.clone(), b.clone()) for w, b in self.layers]
        return state
