"""Stacked networks: K independent MLPs of one shape as batched matmuls, explicit backward.

The learning core shared by the actor-critic learners (DDPG here; TD3 and SAC plug in the
same way: twin critics are a stack of 2K, a Gaussian actor is an MLP with two outputs).

- :class:`ParamStore`: one flat float32 tensor holding every stacked weight of a learner
  (views by name), so that Adam and the Polyak update are one kernel each over all K seeds
  and all networks (each element has its own Adam moments: K seeds in one store train
  exactly as K separate optimisers would).
- :class:`StackedMLP`: y = f(x W_1 + b_1) ... W_L + b_L per seed k, weights (K, in, out),
  inputs (K, B, in), through ``torch.baddbmm``; ``backward`` is the vector-Jacobian product
  written out (dW = h^T g, db = sum g, dh = g W^T, tanh' = 1 - h^2), with a choice of the rows
  that feed the weight gradients and of the rows/columns whose input gradient is returned
  (one critic pass serves the TD loss on (s, a) and the actor's dQ/da on (s, mu(s))).

No autograd: the update is a fixed list of torch ops whatever K is (about 110 for DDPG); at
the paper's sizes (64x64, batch 32) torch's per-op overhead, not arithmetic, is the cost of an
update of one seed (for 8 seeds, arithmetic is about half of it).

One implementation of each operation, torch's own (``torch.tanh``, the Adam formulas as
tensor ops): the trained bits depend on the config and the torch build only, never on a check
of the processor at run time. Element-wise ops and reductions do not depend on K, so seed k of
an ensemble equals seed k alone bit for bit wherever torch's batched matmul does
(:func:`stack_mismatches`).
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import torch
from torch import nn

_ACTIVATIONS = ("tanh", "relu")


def numerics() -> dict[str, str]:
    """What trained bits hang on beside the config: torch's version and the CPU capability
    its kernels dispatch to (recorded with a policy, printed by the training benchmark)."""
    return {"torch": torch.__version__, "cpu_capability": torch.backends.cpu.get_cpu_capability()}


class ParamStore:
    """Named stacked tensors as views into one flat float32 tensor ``flat``."""

    def __init__(self, shapes: dict[str, tuple[int, ...]]):
        self.shapes = dict(shapes)
        total = sum(math.prod(s) for s in self.shapes.values())
        self.flat = torch.zeros(total)
        self.views = self.views_of(self.flat)

    def views_of(self, flat: torch.Tensor) -> dict[str, torch.Tensor]:
        """The named views of this layout into another flat tensor of the same size."""
        out, off = {}, 0
        for name, shape in self.shapes.items():
            n = math.prod(shape)
            out[name] = flat[off:off + n].view(shape)
            off += n
        return out

    def like(self) -> "ParamStore":
        """A zero store of the same layout (gradients, target networks)."""
        return ParamStore(self.shapes)

    def __getitem__(self, name: str) -> torch.Tensor:
        return self.views[name]


class StackedMLP:
    """K MLPs ``sizes[0] -> ... -> sizes[-1]`` with ``activation`` between layers (none after
    the last), weights in a :class:`ParamStore` under ``<name>.<layer>.w`` (K, in, out) and
    ``<name>.<layer>.b`` (K, 1, out)."""

    def __init__(self, name: str, sizes: Sequence[int], k: int, activation: str = "tanh"):
        if activation not in _ACTIVATIONS:
            raise ValueError(f"activation must be one of {_ACTIVATIONS}, got {activation!r}")
        self.name = name
        self.sizes = tuple(int(s) for s in sizes)
        self.k = int(k)
        self.activation = activation
        self.n_layers = len(self.sizes) - 1

    def shapes(self) -> dict[str, tuple[int, ...]]:
        out = {}
        for i in range(self.n_layers):
            out[f"{self.name}.{i}.w"] = (self.k, self.sizes[i], self.sizes[i + 1])
            out[f"{self.name}.{i}.b"] = (self.k, 1, self.sizes[i + 1])
        return out

    def bind(self, store: ParamStore) -> "BoundParams":
        """[w_0, b_0, w_1, b_1, ...] views of this network in ``store`` (:class:`BoundParams`)."""
        return BoundParams([store[n] for n in self.shapes()])

    def load_linear(self, params: list[torch.Tensor], k: int, net: nn.Sequential) -> None:
        """Copy the nn.Linear layers of ``net`` (torch layout W (out, in)) into seed k."""
        linears = [m for m in net if isinstance(m, nn.Linear)]
        for i, lin in enumerate(linears):
            params[2 * i][k].copy_(lin.weight.detach().t())
            params[2 * i + 1][k, 0].copy_(lin.bias.detach())

    def to_linear(self, params: list[torch.Tensor], k: int, net: nn.Sequential) -> None:
        """Copy seed k into the nn.Linear layers of ``net`` (the inverse of load_linear)."""
        linears = [m for m in net if isinstance(m, nn.Linear)]
        with torch.no_grad():
            for i, lin in enumerate(linears):
                lin.weight.copy_(params[2 * i][k].t())
                lin.bias.copy_(params[2 * i + 1][k, 0])

    def forward(self, params: list[torch.Tensor], x: torch.Tensor
                ) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """Output (K, B, out) and the layer inputs [x, h_1, ..., h_{L-1}] for ``backward``."""
        params = _bound(params)
        acts = [x]
        h = x
        for i in range(self.n_layers):
            w = params[2 * i]
            if i == self.n_layers - 1:
                h = _affine(h, w, params[2 * i + 1], wt=params.transposed[i])
                continue
            # in place: z is not kept (fewer live buffers)
            z = _affine(h, w, params.expanded_bias(i, h.shape[1]))
            h = z.tanh_() if self.activation == "tanh" else z.relu_()
            acts.append(h)
        return h, acts

    def _act_grad(self, g: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """g * f'(z) from the activation output h: tanh' = 1 - h^2, relu' = [h > 0].
        In place on g (``backward`` passes only the fresh product of its last matmul)."""
        if self.activation == "tanh":
            return g.addcmul_(g, h * h, value=-1.0)
        return g.mul_(h > 0)

    def backward(self, params: list[torch.Tensor], acts: list[torch.Tensor], g: torch.Tensor,
                 grads: Optional[list[torch.Tensor]] = None, weight_rows: slice = slice(None),
                 input_rows: Optional[slice] = None, input_cols: slice = slice(None)
                 ) -> Optional[torch.Tensor]:
        """Back-propagate dL/dy ``g`` (K, B, out).

        Writes dL/dW, dL/db from the rows ``weight_rows`` of the batch into ``grads`` (same
        order as ``params``; None: no weight gradients) and returns dL/dx of the rows
        ``input_rows``, columns ``input_cols`` (None: no input gradient).
        """
        params = _bound(params)
        if grads is not None:
            grads = _bound(grads)
        all_rows = weight_rows == _ALL_ROWS       # no slice op where every row counts
        for i in reversed(range(self.n_layers)):
            if i < self.n_layers - 1:
                g = self._act_grad(g, acts[i + 1])
            if grads is not None:
                gi = g if all_rows else g[:, weight_rows]
                hi = acts[i] if all_rows else acts[i][:, weight_rows]
                if gi.shape[2] == 1:        # see _affine: no width-1 matmul
                    torch.sum(hi * gi, dim=1, out=grads.rows[i])
                else:
                    torch.bmm(hi.transpose(1, 2), gi, out=grads[2 * i])
                torch.sum(gi, dim=1, keepdim=True, out=grads[2 * i + 1])
            if i > 0:
                wt = params.transposed[i]
                if wt.shape[1] == 1:        # an outer product: one rounding per element
                    g = g * wt
                else:
                    g = torch.bmm(g, wt)
            elif input_rows is not None:
                w = params.input_weight(input_cols)
                if w.shape[1] == 1:
                    return (g[:, input_rows] * w).sum(dim=2, keepdim=True)
                return torch.bmm(g[:, input_rows], w.transpose(1, 2))
        return None


_ALL_ROWS = slice(None)


class BoundParams(list):
    """[w_0, b_0, w_1, b_1, ...] of one stacked network (views into a :class:`ParamStore`),
    with the views the update needs made once: each weight's transpose, each weight as
    (K, in * out) rows, the input weight's column slices, each bias expanded to a batch's rows.
    Views follow the store's in-place updates, so they stay true; making them once saves a view
    op (1-3 us) per use per step. ``forward`` and ``backward`` take a plain list of tensors too
    (it is bound for the call: :func:`_bound`).
    """

    def __init__(self, tensors: Sequence[torch.Tensor]):
        super().__init__(tensors)
        self.transposed = [w.transpose(1, 2) for w in self[0::2]]
        self.rows = [w.view(w.shape[0], -1) for w in self[0::2]]
        self._input_weights: dict[tuple, torch.Tensor] = {}
        self._expanded_biases: dict[tuple, torch.Tensor] = {}

    def input_weight(self, cols: slice) -> torch.Tensor:
        """The rows ``cols`` of the first weight, (K, len(cols), out)."""
        key = (cols.start, cols.stop, cols.step)
        w = self._input_weights.get(key)
        if w is None:
            w = self._input_weights[key] = self[0][:, cols]
        return w

    def expanded_bias(self, i: int, rows: int) -> torch.Tensor:
        """Layer i's bias broadcast to (K, rows, out), the form ``baddbmm`` expands it to
        anyway (made once per row count: the expand op it saves costs about 1 us a layer)."""
        key = (i, rows)
        e = self._expanded_biases.get(key)
        if e is None:
            b = self[2 * i + 1]
            e = self._expanded_biases[key] = b.expand(b.shape[0], rows, b.shape[2])
        return e


def _bound(params: Sequence[torch.Tensor]) -> BoundParams:
    """``params`` as a :class:`BoundParams` (a plain list is bound for this call only)."""
    return params if isinstance(params, BoundParams) else BoundParams(params)


def stack_mismatches(net: StackedMLP, alone_k: int, rows: Sequence[int], draws: int = 2
                     ) -> list[int]:
    """The row counts at which ``net`` (K stacked networks) computes some group of
    ``alone_k`` of them other than a stack of those ``alone_k`` alone: forward output, weight
    and input gradients, on random weights and inputs (``draws`` each), one torch thread as the
    trainer.

    Seed k of an ensemble equals seed k alone only while torch's CPU batched matmul gives each
    matrix of a batch the bits it gives that matrix alone; at the paper's sizes it does, at
    some others it does not (on an AMD EPYC: ``baddbmm`` of 3 rows x 50 x 50, the second
    matrix of a batch of 2 against the same alone, in 20 of 20 draws; the first matched, and
    64-byte-aligned per-seed storage changed nothing: the cause is inside torch's batched
    matmul), which no ordering of ours can change.
    The trainer warns when this is so.
    """
    alone = StackedMLP(net.name, net.sizes, alone_k, net.activation)
    g = torch.Generator().manual_seed(0)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    bad = []
    try:
        for r in sorted(set(int(r) for r in rows)):
            for _ in range(draws):
                params = [torch.randn(shape, generator=g) * 0.3 for shape in net.shapes().values()]
                x = torch.randn(net.k, r, net.sizes[0], generator=g)
                full = _forward_backward(net, params, x)
                if any(not all(torch.equal(a, b[j:j + alone_k]) for a, b in zip(
                        _forward_backward(alone, [p[j:j + alone_k].clone() for p in params],
                                          x[j:j + alone_k].clone()), full))
                       for j in range(0, net.k, alone_k)):
                    bad.append(r)
                    break
    finally:
        torch.set_num_threads(threads)
    return bad


def _forward_backward(net: StackedMLP, params: list[torch.Tensor], x: torch.Tensor
                      ) -> list[torch.Tensor]:
    """Output, weight gradients and input gradient of ``net`` for dL/dy = y."""
    y, acts = net.forward(params, x)
    grads = [torch.empty_like(p) for p in params]
    dx = net.backward(params, acts, y.clone(), grads, input_rows=slice(None))
    return [y, dx, *grads]


def _affine(h: torch.Tensor, w: torch.Tensor, b: torch.Tensor,
            wt: Optional[torch.Tensor] = None) -> torch.Tensor:
    """h w + b per seed, (K, B, in) x (K, in, out) + (K, 1, out).

    A layer of width 1 (the Q and action outputs) is an element-wise product and a sum, not a
    matmul: torch's CPU bmm takes another code path (another summation order) for a batch of
    one than for a batch of K, so a lone seed would differ in the last bits from the same seed
    in an ensemble; element-wise ops and reductions do not depend on K. ``wt``: w transposed,
    where the caller has it made already.
    """
    if w.shape[2] == 1:
        return (h * (w.transpose(1, 2) if wt is None else wt)).sum(dim=2, keepdim=True) + b
    return torch.baddbmm(b, h, w)


def clip_grad_norm_per_seed(grads: list[torch.Tensor], max_norm: float) -> None:
    """Scale each seed's gradients of one network so that their joint 2-norm <= max_norm."""
    sq = sum(g.square().sum(dim=tuple(range(1, g.dim()))) for g in grads)
    scale = (max_norm / (sq.sqrt() + 1e-6)).clamp_(max=1.0)
    for g in grads:
        g.mul_(scale.view(-1, *([1] * (g.dim() - 1))))


class FlatAdam:
    """Adam (Kingma & Ba 2015) on one flat tensor, as ``torch.optim.Adam`` defines it (no
    weight decay, no amsgrad), written with public in-place tensor ops: five kernels a step.

    Why not ``torch.optim.Adam``: its Python bookkeeping (param groups, state dicts,
    capturable checks) costs about 0.2 ms a step, a fifth of a whole DDPG update at the
    paper's sizes, and its fused kernel rounds otherwise. Element-wise, so K seeds in one flat
    tensor keep their own moments.
    """

    def __init__(self, param: torch.Tensor, grad: torch.Tensor, lr: float,
                 betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.param, self.grad = param, grad
        self.lr, self.betas, self.eps = float(lr), betas, float(eps)
        self.exp_avg = torch.zeros_like(param)
        self.exp_avg_sq = torch.zeros_like(param)
        self.steps = 0
        # float32 0-dim operands: a Python float operand costs a wrapped tensor per call
        # (about 2 us); the kernel reads either as the same float32 value
        self._b2 = torch.tensor(float(betas[1]), dtype=param.dtype)
        self._eps = torch.tensor(self.eps, dtype=param.dtype)

    def step(self) -> None:
        b1, b2 = self.betas
        self.steps += 1
        bc1 = 1.0 - b1 ** self.steps
        bc2_sqrt = math.sqrt(1.0 - b2 ** self.steps)
        self.exp_avg.lerp_(self.grad, 1.0 - b1)
        self.exp_avg_sq.mul_(self._b2).addcmul_(self.grad, self.grad, value=1.0 - b2)
        # the denominator overwrites the gradient, which the moments no longer need (the
        # next backward writes every element anew): one flat buffer fewer in the cache
        denom = torch.sqrt(self.exp_avg_sq, out=self.grad)
        if bc2_sqrt != 1.0:     # x / 1 = x exactly; 1.0 from step 37 412 on (b2 = 0.999)
            denom.div_(bc2_sqrt)
        denom.add_(self._eps)
        self.param.addcdiv_(self.exp_avg, denom, value=-self.lr / bc1)

    def state_dict(self) -> dict:
        return {"exp_avg": self.exp_avg.clone(), "exp_avg_sq": self.exp_avg_sq.clone(),
                "steps": self.steps}

    def load_state_dict(self, sd: dict) -> None:
        self.exp_avg.copy_(sd["exp_avg"])
        self.exp_avg_sq.copy_(sd["exp_avg_sq"])
        self.steps = int(sd["steps"])


class ActorCriticViews:
    """The named views of a learner's actor and critic stacks in its three stores (weights,
    gradients, target weights), shared by every actor-critic learner (DDPG, TD3, SAC).

    Needs ``actor_net``, ``critic_net`` (:class:`StackedMLP`) and ``params``, ``grads``,
    ``target`` (:class:`ParamStore`) on the learner; call ``_bind()`` after any of them changes.
    """

    def _bind(self) -> None:
        self._pa = self.actor_net.bind(self.params)
        self._pc = self.critic_net.bind(self.params)
        self._ga = self.actor_net.bind(self.grads)
        self._gc = self.critic_net.bind(self.grads)
        self._ta = self.actor_net.bind(self.target)
        self._tc = self.critic_net.bind(self.target)
