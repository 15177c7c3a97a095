"""The learner's per-step savings compute what the plain forms compute, bit for bit.

training/learners/ddpg.py and training/learners/stacked.py reuse a sample's storage, a noise buffer, a stats
row per step and 0-dim scalar operands, skip Adam's division once it divides by 1, and check
the losses with one sum. Each saving is checked here against the form it replaces.
"""
import pytest
import torch

from training.learners.ddpg import (DDPGConfig, DDPGLearner, ReplayBuffer, SampledBatch, StepStats,
                           randn_rows)
from training.learners.stacked import FlatAdam


def _filled(k: int, o: int = 3, n: int = 200, seed: int = 0) -> ReplayBuffer:
    g = torch.Generator().manual_seed(seed)
    buf = ReplayBuffer(500, o, k)
    buf.add(torch.randn(k * n, o, generator=g), torch.rand(k * n, 1, generator=g),
            torch.randn(k * n, generator=g), torch.randn(k * n, o, generator=g),
            (torch.rand(k * n, generator=g) < 0.1).float())
    return buf


@pytest.mark.parametrize("k", [1, 3])
def test_a_sample_drawn_into_reused_storage_equals_a_fresh_one(k):
    buf = _filled(k)
    gens = [[torch.Generator().manual_seed(10 + j) for j in range(k)] for _ in range(2)]
    out = SampledBatch(k, 16, 3)
    for _ in range(3):
        fresh = [c.clone() for c in buf.sample(16, gens[0])]
        reused = buf.sample(16, gens[1], out=out)
        assert all(torch.equal(a, b) for a, b in zip(fresh, reused))
        assert reused[0].data_ptr() == out.columns[0].data_ptr()      # no new storage
    other = buf.sample(8, gens[1], out=out)            # another batch size: fresh storage
    assert other[0].shape == (k, 8, 3) and other[0].data_ptr() != out.columns[0].data_ptr()


def test_pooled_noise_equals_fresh_noise():
    a = [torch.Generator().manual_seed(s) for s in (1, 2)]
    b = [torch.Generator().manual_seed(s) for s in (1, 2)]
    pool: dict = {}
    for _ in range(3):
        fresh = randn_rows((4, 1), a)
        pooled = randn_rows((4, 1), b, pool)
        assert torch.equal(fresh, pooled)
    assert len(pool) == 1 and pool[(4, 1)][0].data_ptr() == pooled.data_ptr()


def _adam_pair(steps_done: int):
    g = torch.Generator().manual_seed(steps_done)
    p0 = torch.randn(257, generator=g)
    mine = p0.clone()
    grad = torch.empty(257)
    flat = FlatAdam(mine, grad, 8e-4)
    ref = torch.nn.Parameter(p0.clone())
    opt = torch.optim.Adam([ref], lr=8e-4, foreach=False, fused=False)
    if steps_done:              # the same moments and step count in both
        m, v = torch.randn(257, generator=g) * 0.1, torch.rand(257, generator=g) * 0.01
        flat.exp_avg.copy_(m), flat.exp_avg_sq.copy_(v)
        flat.steps = steps_done
        ref.grad = torch.zeros(257)
        opt.step()              # creates the state; then overwrite it
        ref.data.copy_(p0)
        opt.state[ref].update(exp_avg=m.clone(), exp_avg_sq=v.clone(),
                              step=torch.tensor(float(steps_done)))
    return flat, grad, mine, opt, ref, g


@pytest.mark.parametrize("steps_done", [0, 5, 36_000, 40_000])
def test_flat_adam_is_torch_adam_bit_for_bit_with_and_without_the_division(steps_done):
    """From step 37 412 (beta2 = 0.999) sqrt(1 - beta2^t) is 1.0 in float64 and FlatAdam
    skips the division by it; torch.optim.Adam divides. The results must be the same bits."""
    flat, grad, mine, opt, ref, g = _adam_pair(steps_done)
    for _ in range(3):
        step_grad = torch.randn(257, generator=g)
        grad.copy_(step_grad)
        ref.grad = step_grad.clone()
        flat.step()
        opt.step()
        assert torch.equal(mine, ref.detach())
    divides = (1.0 - 0.999 ** (steps_done + 1)) ** 0.5 != 1.0
    assert divides == (steps_done + 1 < 37_412)          # both paths are exercised


def _learner(chunk: int, k: int = 2, **over) -> DDPGLearner:
    cfg = DDPGConfig(actor_hidden=(8,), critic_hidden=(8,), batch_size=8, learning_starts=0,
                     **over)
    lrn = DDPGLearner(3, cfg, seeds=list(range(k)))
    lrn.buffer = _filled(k)
    lrn._stats = StepStats(k, cfg.batch_size, chunk=chunk)
    return lrn


def test_the_logged_statistics_do_not_depend_on_the_block_they_are_reduced_in():
    """Rows gathered 1, 3 or 256 at a time (and a caller's batch of another size between)
    give the same sums; and the sums are the per-step means the log documents."""
    out = {}
    for chunk in (1, 3, 256):
        lrn = _learner(chunk)
        g = torch.Generator().manual_seed(5)
        odd = (torch.randn(2, 5, 3, generator=g), torch.rand(2, 5, 1, generator=g),
               torch.randn(2, 5, 1, generator=g), torch.randn(2, 5, 3, generator=g),
               torch.zeros(2, 5, 1))
        rows = []
        for i in range(11):
            lrn.gradient_step(odd if i == 4 else None)
            if i in (6, 10):
                rows.append(lrn.pop_stats())
        out[chunk] = rows
    assert out[1] == out[3] == out[256]
    assert out[1][0][0]["gradient_steps"] == 7.0


def test_the_statistics_are_the_documented_means():
    lrn = _learner(4, k=1)
    batch = tuple(c.clone() for c in lrn.buffer.sample(8, [torch.Generator().manual_seed(1)]))
    closs, aloss, td, pre, a_pi, q_pi, *_ = lrn._losses(batch)
    want = {"critic_loss": closs.item(), "actor_loss": aloss.item(),
            "q_mean": q_pi.mean().item(), "actor_preact_abs": pre.abs().mean().item(),
            "actor_saturated_frac": (pre.abs() > 2.65).float().mean().item()}
    lrn.gradient_step(batch)
    got = lrn.pop_stats()[0]
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-6, abs=1e-7), key


def test_a_sum_of_losses_that_overflows_is_not_taken_for_a_nan():
    """The per-step check sums every seed's losses once; a sum that overflows while each loss
    is finite falls back to the loss-by-loss check and the step goes on."""
    k = 40
    lrn = _learner(256, k=k)
    b = 8
    obs = torch.zeros(k, b, 3)
    huge = torch.full((k, b, 1), 6e18)          # td^2 ~ 3.6e37 a row: finite; 40 seeds: inf
    batch = (obs, torch.zeros(k, b, 1), huge, obs, torch.ones(k, b, 1))
    closs, aloss, *_ = lrn._losses(batch)
    assert torch.isfinite(closs).all() and not torch.isfinite((closs + aloss).sum())
    lrn.gradient_step(batch)
    assert lrn.gradient_steps_done == 1 and torch.isfinite(lrn.params.flat).all()


def test_one_seed_with_an_infinite_loss_is_named():
    lrn = _learner(256, k=3)
    obs = torch.zeros(3, 8, 3)
    rew = torch.zeros(3, 8, 1)
    rew[1] = float("inf")
    before = lrn.params.flat.clone()
    with pytest.raises(Exception, match=r"seed\(s\) \[1\]"):
        lrn.gradient_step((obs, torch.zeros(3, 8, 1), rew, obs, torch.ones(3, 8, 1)))
    assert torch.equal(before, lrn.params.flat)
    lrn.gradient_step()                          # the stats row of the refused step is not kept
    assert lrn._stats.count == 1


def test_the_fingerprint_tool_names_what_differs(tmp_path, capsys):
    """tools/learner_fingerprints.py --compare: exit 0 when every fingerprint is equal, 1 and
    the differing cases named otherwise (its --out mode is what was run across commits)."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "tools" / "learner_fingerprints.py"
    spec = importlib.util.spec_from_file_location("learner_fingerprints", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text('{"ddpg/K1": {"state": ["ab"]}, "trainer": {"state": "cd"}}')
    b.write_text('{"ddpg/K1": {"state": ["ab"]}, "trainer": {"state": "ce"}}')
    assert tool.main(["--compare", str(a), str(a)]) == 0
    assert "2 of 2 fingerprints equal" in capsys.readouterr().out
    assert tool.main(["--compare", str(a), str(b)]) == 1
    assert "1 of 2 fingerprints equal; differ: trainer" in capsys.readouterr().out
    case = tool.learner_case("ddpg", [0, 1], updates=3)
    assert case == tool.learner_case("ddpg", [0, 1], updates=3)            # deterministic
    assert case["state"][0] != case["state"][1]                            # per seed
