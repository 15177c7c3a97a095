"""Shipped policies describe themselves (training/ship_policy.py), and the held-out
benchmark's learned groups come from the shipped group files, not from training's output."""
import hashlib
import json

import pytest

from training import ship_policy
from training.benchmark import GROUPS_DIR, MIN_SEEDS, discover_runs
from training.train import Trainer
from training_kit import tiny_config

_SELF_DESCRIBING = ("config", "training", "log_summary", "validation_evaluation",
                    "weights_sha256", "numerics")


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A short run whose validation is small (one path, two MDP episodes)."""
    run = tmp_path_factory.mktemp("runs") / "ddpg_paper_s3"
    cfg = tiny_config(total=320, seed=3)
    cfg.validation.n_paths, cfg.validation.n_episodes = 1, 2
    Trainer(cfg, run, progress=False).run()
    return run


def test_a_shipped_policy_carries_its_config_seed_log_and_validation(tiny_run, tmp_path):
    dst = ship_policy.ship(tiny_run / "policy_final.json", "mine", dest_dir=tmp_path)
    meta = json.loads(dst.read_text())
    assert all(k in meta for k in _SELF_DESCRIBING)
    assert meta["name"] == "mine" and meta["weights_file"] == "mine.safetensors"
    assert meta["config"]["seed"] == 3 and meta["training"]["seed"] == 3
    assert meta["log_summary"]["summary"]["env_steps"] == 320
    assert meta["log_summary"]["summary"]["status"] == "completed"
    assert meta["validation_evaluation"]["success_rate"] in (0.0, 0.5, 1.0)   # 2 episodes
    assert meta["validation_evaluation"]["rms_cte_L"] > 0
    weights = (tmp_path / "mine.safetensors").read_bytes()
    assert weights == (tiny_run / "policy_final.safetensors").read_bytes()
    assert hashlib.sha256(weights).hexdigest() == meta["weights_sha256"]


def test_group_shipping_names_files_by_run_folder_and_the_benchmark_finds_them(
        tiny_run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ship_policy, "GROUPS", tmp_path)
    assert ship_policy.main(["--group", "--which", "final", "--run-dir", str(tiny_run)]) == 0
    assert (tmp_path / "ddpg_paper_s3.json").is_file()
    assert discover_runs(tmp_path) == {"ddpg_paper": [tmp_path / "ddpg_paper_s3.json"]}
    capsys.readouterr()


def test_bad_ship_requests_are_refused_with_exit_2(tiny_run, tmp_path, capsys):
    assert ship_policy.main(["--run-dir", str(tiny_run), str(tiny_run)]) == 2
    assert "several only with --group" in capsys.readouterr().err
    assert ship_policy.main(["--run-dir", str(tmp_path / "nothing")]) == 2
    assert "ship_policy:" in capsys.readouterr().err


def test_the_benchmarks_learned_groups_are_shipped_and_self_describing():
    """From a fresh clone: the groups are in the agent package, each seed's file with its
    config, seed, log summary and validation evaluation."""
    groups = discover_runs()
    assert {"ddpg_paper", "sac_paper", "td3_paper"} <= set(groups)
    assert all(p.parent == GROUPS_DIR for paths in groups.values() for p in paths)
    for name in ("ddpg_paper", "sac_paper", "td3_paper"):
        assert len(groups[name]) >= MIN_SEEDS
    for paths in groups.values():
        for p in paths:
            meta = json.loads(p.read_text())
            assert all(k in meta for k in _SELF_DESCRIBING if k != "numerics"), p.name
            assert p.stem == f"{meta['config']['name']}_s{meta['training']['seed']}"


def _recorded_run(tiny_run, root, rudder_weight: float):
    """A run folder with three snapshots (copies of one policy), each JSON with its figures."""
    import yaml
    run = root / f"r{rudder_weight}"
    (run / "snapshots").mkdir(parents=True)
    rows = [(100, 0.9, 0.50, 10.0), (200, 0.9, 0.40, 12.0), (300, 0.2, 0.10, 5.0)]
    meta = json.loads((tiny_run / "policy_final.json").read_text())
    for step, ok, rms, rudder in rows:
        stem = run / "snapshots" / f"step_{step:08d}"
        stem.with_suffix(".safetensors").write_bytes(
            (tiny_run / "policy_final.safetensors").read_bytes())
        meta["training"]["validation"] = {"success_rate": ok, "n_completed": 0,
                                          "rms_cte_L": rms, "mean_abs_rudder_deg": rudder}
        stem.with_suffix(".json").write_text(json.dumps(meta))
    (run / "config.yaml").write_text(yaml.safe_dump({"validation": {
        "min_success": 0.5, "selection_rule": "priced_error",
        "selection_rudder_weight_L_per_deg": rudder_weight}}))
    return run


def test_selected_ranks_the_recorded_validations_again_under_the_rule(tiny_run, tmp_path):
    # priced at 0.02 L/deg: 0.50 + 0.20 = 0.70 against 0.40 + 0.24 = 0.64; at 0.1 L/deg
    # 1.50 against 1.60; step 300 has the least error but fails min_success
    for weight, want in ((0.02, "step_00000200"), (0.1, "step_00000100")):
        path, done = ship_policy.select(_recorded_run(tiny_run, tmp_path, weight))
        assert path.stem == want and done["selected"] == want
        assert done["rule"] == "priced_error" and (done["candidates"], done["qualified"]) == (3, 2)
    bare = tmp_path / "bare"
    bare.mkdir()
    with pytest.raises(ValueError, match="--rule-config"):
        ship_policy.select(bare)


def test_selected_over_several_runs_takes_the_best_of_all(tiny_run, tmp_path, monkeypatch):
    cheap, dear = _recorded_run(tiny_run, tmp_path, 0.02), _recorded_run(tiny_run, tmp_path, 0.1)
    path, done = ship_policy.select([dear, cheap])          # ranked by the first run's rule
    assert path.parent.parent == dear and done["selected"] == f"snapshots/step_00000100"
    assert done["runs"] == [dear.name, cheap.name] and done["candidates"] == 6
    monkeypatch.setattr(ship_policy, "MODELS", tmp_path / "models")
    assert ship_policy.main(["--which", "selected", "--name", "best", "--run-dir", str(dear),
                             str(cheap)]) == 0
    assert (tmp_path / "models" / "best.json").is_file()
