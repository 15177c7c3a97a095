"""The training benchmark's own accounting (training/speed/trainer.py), without SB3: the timed
loop runs the gradient steps the update reading owes, and its phase split adds up."""
import pytest

from training.speed.trainer import bench_ensemble, bench_ours, main, phases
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


def test_ensemble_section_reports_every_pair_in_time_order_and_their_median():
    k, repeats = 2, 3
    out = bench_ensemble(tiny_config, 160, k, repeats)
    pairs = out["pairs"]
    assert len(pairs) == repeats == out["repeats"]
    ends = [p["end_s"] for p in pairs]
    assert ends == sorted(ends) and ends[0] > 0
    for p in pairs:      # each pair's ratio: k seeds per unit of time against one seed
        assert p["ratio"] == pytest.approx(
            k * p["steps_per_s_per_seed"] / p["single_steps_per_s"], rel=0.01, abs=0.01)
    ratios = sorted(p["ratio"] for p in pairs)
    assert out["ratio_min"] == ratios[0] and out["ratio_max"] == ratios[-1]
    assert out["ratio_vs_single"] == pytest.approx(ratios[1], abs=0.011)   # the median of 3


@pytest.mark.parametrize("args", [["--steps", "0"], ["--ensemble-k", "-1"],
                                  ["--ensemble-repeats", "0"]])
def test_bad_arguments_exit_2_before_anything_runs(args, capsys):
    assert main(args) == 2
    assert "bench_train: need" in capsys.readouterr().err
