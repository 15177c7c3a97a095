"""The stacked learner core (training/learners/stacked.py): a stack of seeds computes each
seed as alone (the trainer warns where torch's matmul does not), and a run records what its
bits hang on beside the config."""
import json

import pytest
import torch

from training.config import ConfigError, config_from_dict
from training.learners.stacked import StackedMLP, stack_mismatches
from training.train import Trainer
from training_kit import tiny_config


@pytest.fixture
def one_thread():
    """One torch thread, as the trainer runs, then back."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("rows, width", [(32, 64), (16, 64), (10, 50), (7, 13), (5, 3)])
def test_a_seed_in_a_stack_has_the_outputs_it_has_alone(rows, width, one_thread):
    """Seed k of K = 3 equals the same seed alone, bit for bit, outputs and activations, also
    at sizes whose element count is not a whole number of vector registers."""
    g = torch.Generator().manual_seed(0)
    k = 3
    sizes = (5, width, width, 1)
    stack, alone = StackedMLP("a", sizes, k), StackedMLP("a", sizes, 1)
    params = [torch.randn(k, 5, width, generator=g), torch.randn(k, 1, width, generator=g),
              torch.randn(k, width, width, generator=g) * 0.3, torch.randn(k, 1, width, generator=g),
              torch.randn(k, width, 1, generator=g), torch.randn(k, 1, 1, generator=g)]
    x = torch.randn(k, rows, 5, generator=g) * 2
    y, acts = stack.forward(params, x)
    for j in range(k):
        y1, acts1 = alone.forward([p[j:j + 1].clone() for p in params], x[j:j + 1].clone())
        assert torch.equal(y1[0], y[j])
        assert all(torch.equal(a1[0], a[j]) for a1, a in zip(acts1, acts))


def test_tanh_layers_are_torchs_tanh(one_thread):
    """One tanh implementation: a hidden layer's output is torch.tanh of its affine map."""
    g = torch.Generator().manual_seed(1)
    net = StackedMLP("a", (4, 8, 1), 2)
    params = [torch.randn(s, generator=g) for s in net.shapes().values()]
    x = torch.randn(2, 6, 4, generator=g)
    _, acts = net.forward(params, x)
    assert torch.equal(acts[1], torch.tanh(torch.baddbmm(params[1], x, params[0])))


def test_the_removed_tanh_kernel_setting_is_refused_with_its_field():
    with pytest.raises(ConfigError, match=r"ddpg.*tanh_kernel"):
        config_from_dict({"ddpg": {"tanh_kernel": "torch"}})


def test_the_paper_sizes_stack_as_the_seeds_alone():
    """What the ensemble = alone tests rely on, at every row count the trainer uses."""
    for net, alone_k in ((StackedMLP("actor", (7, 64, 64, 1), 8), 1),
                         (StackedMLP("critic", (8, 64, 64, 1), 16), 2)):
        assert stack_mismatches(net, alone_k, (16, 32, 64)) == []


def test_a_run_records_torchs_version_and_capability(tmp_path):
    Trainer(tiny_config(total=320), tmp_path / "r", progress=False).run()
    meta = json.loads((tmp_path / "r" / "policy_final.json").read_text())
    assert meta["numerics"] == {"torch": torch.__version__,
                                "cpu_capability": torch.backends.cpu.get_cpu_capability()}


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
    assert "not bit for bit that seed trained alone" in err
    assert "actor at [8, 32] rows, critic at [32, 64] rows" in err
    for seed in (3, 5):
        log = (tmp_path / "e" / f"ddpg_paper_s{seed}" / "train.log").read_text()
        assert "warning: at these sizes torch's batched matmul" in log
    assert tr.seeds == [3, 5]
    monkeypatch.setattr(torch, "baddbmm", real)
    Trainer(tiny_config(total=320), tmp_path / "f", progress=False, seeds=[3, 5])
    assert "warning" not in capsys.readouterr().err
