"""The training benchmark's own accounting (training/bench_train.py), without SB3: the timed
loop runs the gradient steps the update reading owes, and its phase split adds up."""
import pytest

from training.bench_train import bench_ours, main, phases
from training_kit import tiny_config


@pytest.mark.parametrize("every", [10, 5])
def test_timed_loop_runs_the_owed_gradient_steps_and_its_phases_add_up(every):
    cfg = tiny_config()
    cfg.ddpg.train_every_transitions = every
    t = bench_ours(cfg, 480)
    assert t.env_steps == 480
    # one gradient step per `every` transitions once 64 are stored (from 56 on: the batch of
    # 8 that fills the buffer to 64 already owes its share), as the trainer itself counts
    assert abs(t.gradient_steps - (480 - 56) / every) <= 1, t.gradient_steps
    assert 0 < t.collect_s and 0 < t.learn_s
    assert t.collect_s + t.learn_s <= t.wall_s        # the rest: log rows, loop bookkeeping
    p = phases(t, 1_280_000, 8)
    scale = 1_280_000 / 480
    assert p["collect_full_run_s"] == pytest.approx(t.collect_s * scale, abs=0.05)
    assert p["learn_full_run_s"] == pytest.approx(t.learn_s * scale, abs=0.05)
    assert p["learn_share"] == pytest.approx(t.learn_s / (t.collect_s + t.learn_s), abs=5e-4)
    assert p["gradient_step_ms"] == pytest.approx(1e3 * t.learn_s / t.gradient_steps, abs=5e-4)
    assert p["collect_ms_per_batched_step"] == pytest.approx(1e3 * t.collect_s / 60, abs=5e-4)


@pytest.mark.parametrize("args", [["--steps", "0"], ["--ensemble-k", "-1"],
                                  ["--ensemble-repeats", "0"]])
def test_bad_arguments_exit_2_before_anything_runs(args, capsys):
    assert main(args) == 2
    assert "bench_train: need" in capsys.readouterr().err
