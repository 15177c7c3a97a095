"""One-pass kernels of :class:`training.learners.stacked.FlatAdam`: the same float32 bits as its torch
ops, in two numba loops instead of five torch kernels.

FlatAdam's torch form (``torch.optim.Adam``'s formulas) is, per element, float32:

    m = lerp(m, g, 1 - b1)                   (fma(w, g - m, m), as torch's CPU lerp)
    v = fma((1 - b2) g, g, v b2)             (torch's mul_ then addcmul_, contracted)
    d = sqrt(v) [/ sqrt(1 - b2^t)] + eps     (the sqrt stays torch's: on AVX2 it is not
                                              the correctly rounded one numpy and numba give)
    p = p + (-lr / (1 - b1^t)) m / d         (addcdiv_: (value m) / d, then the sum)

Which roundings torch's kernels make (a fused multiply-add or not, the order of a product)
is a property of how that torch build was compiled, not of its API, so the fused form is used
only where :func:`matches_torch` has found it bit for bit equal to the torch ops on this
machine (run once per process, on a vector of random values across the steps where the
bias correction is and is not 1); elsewhere FlatAdam keeps its torch ops. Measured on the AMD
EPYC of 2026-12-22: about 12 us instead of 30 us a step for one DDPG seed's 9 154 parameters,
about 74 us instead of 110 us for 8 seeds' 73 232 (torch's sqrt, kept, is about half of it).
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from numba import njit, types
from numba.core.extending import intrinsic

# error_model="numpy": no division-by-zero branch in the loop, so that LLVM vectorises it
_JIT = dict(nogil=True, cache=True, error_model="numpy")


@intrinsic
def _fma(typingctx, a, b, c):
    """a b + c with one rounding (llvm.fma.f32), float32."""
    sig = types.float32(types.float32, types.float32, types.float32)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)
    return sig, codegen


@njit(**_JIT)
def moments_(grad, exp_avg, exp_avg_sq, one_minus_b1, b2, one_minus_b2):
    """Adam's two moments in place, float32 (1-D arrays of one length)."""
    for i in range(grad.shape[0]):
        g = grad[i]
        m = exp_avg[i]
        exp_avg[i] = _fma(one_minus_b1, g - m, m)
        exp_avg_sq[i] = _fma(one_minus_b2 * g, g, exp_avg_sq[i] * b2)


@njit(**_JIT)
def apply_(param, exp_avg, sqrt_v, bc2_sqrt, eps, step_size):
    """param += step_size exp_avg / (sqrt_v / bc2_sqrt + eps), in place, float32 (from step
    37 412 on bc2_sqrt is 1.0, and x / 1 = x exactly: torch's form skips that division, and
    both give the same bits)."""
    for i in range(param.shape[0]):
        d = sqrt_v[i] / bc2_sqrt + eps
        param[i] = param[i] + (step_size * exp_avg[i]) / d


@functools.lru_cache(maxsize=None)
def matches_torch() -> bool:
    """Whether the kernels give the torch ops' bits on this machine (and torch build): a few
    FlatAdam steps of both forms, on either side of step 37 412, on 1 037 random values (a
    length that also exercises the kernels' and torch's scalar tails)."""
    from training.learners.stacked import FlatAdam      # here: training.learners.stacked imports this module
    g = torch.Generator().manual_seed(12)
    n = 1037
    p0 = torch.randn(n, generator=g)
    forms = []
    for fused in (False, True):
        p, grad = p0.clone(), torch.zeros(n)
        opt = FlatAdam(p, grad, 8e-4, fused=fused)
        draws = torch.Generator().manual_seed(13)
        for step in (1, 2, 3, 37_411, 37_412, 37_413):
            opt.steps = step - 1
            grad.copy_(torch.randn(n, generator=draws) * 10.0 ** (step % 4 - 3))
            opt.step()
        forms.append((p, opt.exp_avg, opt.exp_avg_sq))
    return all(torch.equal(a, b) for a, b in zip(*forms))


def numpy_view(t: torch.Tensor) -> np.ndarray:
    """A numpy array sharing a contiguous float32 CPU tensor's memory."""
    if t.dtype != torch.float32 or not t.is_contiguous() or t.dim() != 1:
        raise ValueError("the fused Adam kernels take 1-D contiguous float32 tensors")
    return t.detach().numpy()

