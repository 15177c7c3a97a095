"""The tanh kernels of the stacked learner (training/learners/stacked.py): torch's own, or
2 sigmoid(2x) - 1; which one 'auto' picks, and what a run records of it; and the check that
a stack of seeds computes each seed as alone (the trainer warns where torch's matmul does not)."""
import json

import pytest
import torch

from training.config import ConfigError, config_from_dict
from training.learners.stacked import (TANH_KERNELS, StackedMLP, resolve_tanh_kernel, stack_mismatches,
                              tanh_of_doubled_)
from training.train import Trainer, write_run_config
from training_kit import tiny_config


@pytest.fixture
def one_thread():
    """One torch thread, as the trainer runs (one loop over a tensor, one tail), then back."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_the_sigmoid_form_is_tanh_to_2e_7_and_saturates_exactly():
    x = torch.linspace(-12.0, 12.0, 400_001)
    exact = torch.tanh(x.double())
    y = tanh_of_doubled_(2.0 * x)
    err = (y.double() - exact).abs().max().item()
    assert err <= 2e-7, err
    assert (torch.tanh(x).double() - exact).abs().max().item() <= 5e-8   # torch's, for scale
    big = torch.tensor([-60.0, -20.0, 20.0, 60.0])
    assert tanh_of_doubled_(big).tolist() == [-1.0, -1.0, 1.0, 1.0]
    assert tanh_of_doubled_(torch.zeros(3)).tolist() == [0.0, 0.0, 0.0]


def test_the_sigmoid_form_works_in_place():
    z = torch.randn(2, 32, 64)
    assert tanh_of_doubled_(z).data_ptr() == z.data_ptr()


@pytest.mark.parametrize("tanh_kernel", ["torch", "sigmoid"])
@pytest.mark.parametrize("rows, width", [(32, 64), (16, 64), (10, 50), (7, 13), (5, 3)])
def test_a_seed_in_a_stack_is_computed_as_alone_at_any_size(tanh_kernel, rows, width,
                                                            one_thread):
    """Seed k of K = 3 equals the same seed alone, bit for bit, outputs and activations, also
    at sizes whose element count is not a whole number of vectors (there torch's scalar tail
    loop would give a seed alone other sigmoid bits than in the stack, were it not padded)."""
    g = torch.Generator().manual_seed(0)
    k = 3
    sizes = (5, width, width, 1)
    stack = StackedMLP("a", sizes, k, tanh_kernel=tanh_kernel)
    alone = StackedMLP("a", sizes, 1, tanh_kernel=tanh_kernel)
    params = [torch.randn(k, 5, width, generator=g), torch.randn(k, 1, width, generator=g),
              torch.randn(k, width, width, generator=g) * 0.3, torch.randn(k, 1, width, generator=g),
              torch.randn(k, width, 1, generator=g), torch.randn(k, 1, 1, generator=g)]
    x = torch.randn(k, rows, 5, generator=g) * 2
    y, acts = stack.forward(params, x)
    for j in range(k):
        y1, acts1 = alone.forward([p[j:j + 1].clone() for p in params], x[j:j + 1].clone())
        assert torch.equal(y1[0], y[j])
        assert all(torch.equal(a1[0], a[j]) for a1, a in zip(acts1, acts))


@pytest.mark.parametrize("capability, kernel", [("AVX2", "sigmoid"), ("AVX512", "torch"),
                                                ("DEFAULT", "torch")])
def test_auto_picks_the_sigmoid_form_only_where_torch_runs_avx2(monkeypatch, capability, kernel):
    monkeypatch.setattr(torch.backends.cpu, "get_cpu_capability", lambda: capability)
    assert resolve_tanh_kernel("auto") == kernel
    assert resolve_tanh_kernel("torch") == "torch" and resolve_tanh_kernel("sigmoid") == "sigmoid"
    assert StackedMLP("a", (4, 8, 1), 2).tanh_kernel == "torch"          # the layer's default
    assert StackedMLP("a", (4, 8, 1), 2, tanh_kernel="auto").tanh_kernel == kernel


def test_an_unknown_kernel_is_refused_with_its_name():
    with pytest.raises(ValueError, match=r"tanh_kernel must be one of .*'fast'"):
        resolve_tanh_kernel("fast")
    with pytest.raises(ConfigError, match=r"field 'ddpg'.*tanh_kernel"):
        config_from_dict({"ddpg": {"tanh_kernel": "fast"}})
    assert set(TANH_KERNELS) == {"auto", "torch", "sigmoid"}


def test_the_two_kernels_give_the_same_layer_to_float_rounding():
    """Same weights, both kernels: outputs and input gradients agree to a few 1e-7 (so the
    trained bits differ, the function learnt does not)."""
    torch.manual_seed(0)
    nets = {k: StackedMLP("c", (5, 64, 64, 1), 3, tanh_kernel=k) for k in ("torch", "sigmoid")}
    params = [torch.randn(3, 5, 64) * 0.4, torch.randn(3, 1, 64) * 0.1,
              torch.randn(3, 64, 64) * 0.15, torch.randn(3, 1, 64) * 0.1,
              torch.randn(3, 64, 1) * 0.15, torch.randn(3, 1, 1) * 0.1]
    x = torch.randn(3, 32, 5)
    out = {}
    for k, net in nets.items():
        y, acts = net.forward(params, x)
        dx = net.backward(params, acts, torch.ones_like(y), input_rows=slice(None))
        out[k] = (y, dx)
    torch.testing.assert_close(out["sigmoid"][0], out["torch"][0], rtol=0, atol=2e-6)
    torch.testing.assert_close(out["sigmoid"][1], out["torch"][1], rtol=0, atol=2e-6)
    assert not torch.equal(out["sigmoid"][0], out["torch"][0])      # two kernels, not one


def test_a_run_records_the_kernel_it_used_and_a_resume_must_use_the_same(tmp_path):
    cfg = tiny_config(total=320)
    cfg.checkpoint_interval_steps = 160
    assert cfg.ddpg.tanh_kernel == "auto"             # the shipped configs leave it to 'auto'
    write_run_config(cfg, tmp_path / "r")             # as train.py and a sweep trial do
    here = resolve_tanh_kernel("auto")
    assert f"tanh_kernel: {here}" in (tmp_path / "r" / "config.yaml").read_text()
    tr = Trainer(cfg, tmp_path / "r", progress=False)
    tr.run()
    meta = json.loads((tmp_path / "r" / "policy_final.json").read_text())
    assert meta["numerics"]["tanh_kernel"] == here
    assert meta["numerics"]["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    other = {"torch": "sigmoid", "sigmoid": "torch"}[here]
    again = tiny_config(total=640)
    again.checkpoint_interval_steps = 160
    again.ddpg.tanh_kernel = other
    with pytest.raises(SystemExit, match=r"differs in \['ddpg.tanh_kernel'\]\) \(the checkpoint "
                       rf"was trained with tanh_kernel '{here}'"):
        Trainer(again, tmp_path / "r", progress=False).load_checkpoint()
    again.ddpg.tanh_kernel = here
    Trainer(again, tmp_path / "r", progress=False).load_checkpoint()   # the same: resumes


def test_a_checkpoint_from_before_the_kernel_choice_resumes_with_torchs_tanh(tmp_path):
    cfg = tiny_config(total=320)
    cfg.checkpoint_interval_steps = 160
    cfg.ddpg.tanh_kernel = "torch"
    tr = Trainer(cfg, tmp_path / "old", progress=False)
    tr.run()
    sd = torch.load(tr.checkpoint_path, weights_only=True)
    saved = json.loads(sd["config"])
    del saved["ddpg"]["tanh_kernel"]
    sd["config"] = json.dumps(saved)
    torch.save(sd, tr.checkpoint_path)
    cfg2 = tiny_config(total=640)
    cfg2.checkpoint_interval_steps = 160
    cfg2.ddpg.tanh_kernel = "torch"
    Trainer(cfg2, tmp_path / "old", progress=False).load_checkpoint()
    cfg2.ddpg.tanh_kernel = "sigmoid"
    with pytest.raises(SystemExit, match="ddpg.tanh_kernel"):
        Trainer(cfg2, tmp_path / "old", progress=False).load_checkpoint()


def test_the_paper_sizes_stack_as_the_seeds_alone():
    """What the ensemble = alone tests rely on, at every row count the trainer uses."""
    for net, alone_k in ((StackedMLP("actor", (7, 64, 64, 1), 8, tanh_kernel="auto"), 1),
                         (StackedMLP("critic", (8, 64, 64, 1), 16, tanh_kernel="auto"), 2)):
        assert stack_mismatches(net, alone_k, (16, 32, 64)) == []


def test_a_stack_whose_matmul_depends_on_the_batch_is_reported_and_the_trainer_warns(
        tmp_path, monkeypatch, capsys):
    real = torch.baddbmm

    def batch_dependent(b, h, w, **kw):     # as torch's would be if a batch changed its path
        out = real(b, h, w, **kw)
        if out.shape[0] > 1:
            out[1:] += 1e-3
        return out
    monkeypatch.setattr(torch, "baddbmm", batch_dependent)
    assert stack_mismatches(StackedMLP("a", (4, 16, 16, 1), 3), 1, (8, 5)) == [5, 8]
    tr = Trainer(tiny_config(total=320), tmp_path / "e", progress=False, seeds=[3, 5])
    err = capsys.readouterr().err
    assert "not bit for bit that seed trained alone" in err and "actor at [8, 32] rows, critic at [32, 64] rows" in err
    for seed in (3, 5):
        log = (tmp_path / "e" / f"ddpg_paper_s{seed}" / "train.log").read_text()
        assert "warning: at these sizes torch's batched matmul" in log
    assert tr.seeds == [3, 5]
    monkeypatch.setattr(torch, "baddbmm", real)
    Trainer(tiny_config(total=320), tmp_path / "f", progress=False, seeds=[3, 5])
    assert "warning" not in capsys.readouterr().err
