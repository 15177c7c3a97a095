"""Policy weights files and the DDPG controller (kcs_drl_agent.policy / .controller)."""
import json
import math

import numpy as np
import pytest
import torch

from kcs_drl_agent.controller import DDPGController, default_policy_path
from kcs_drl_agent.observation import ObservationSpec
from kcs_drl_agent.policy import Actor, PolicyLoadError, load_policy, save_policy
from kcs_guidance.runner import run_closed_loop
from kcs_sim.model import initial_state

SPEC = ObservationSpec(scale=(4.0, math.pi, 20.0, 0.25))


def _saved(tmp_path, seed=0):
    torch.manual_seed(seed)
    actor = Actor(4)
    save_policy(actor, tmp_path / "p", {"observation": SPEC.to_dict(),
                                        "controller": {"switch_radius_L": 1.0}})
    return actor, tmp_path / "p.json", tmp_path / "p.safetensors"


def test_save_load_round_trip_gives_identical_actions(tmp_path):
    actor, meta, weights = _saved(tmp_path)
    loaded, md = load_policy(meta)
    obs = torch.randn(100, 4)
    assert torch.equal(actor(obs), loaded(obs))
    assert md["obs_size"] == 4 and md["action_scale_rad"] == pytest.approx(math.radians(35))
    ctrl = DDPGController.from_file(weights)      # either file name works
    assert ctrl.switch_radius_L == 1.0 and ctrl.spec == SPEC


def test_missing_files_are_refused_with_the_name(tmp_path):
    _, meta, weights = _saved(tmp_path)
    weights.unlink()
    with pytest.raises(PolicyLoadError, match=r"missing: .*p\.safetensors"):
        load_policy(meta)
    with pytest.raises(PolicyLoadError, match=r"missing: .*nothing\.json"):
        DDPGController.from_file(tmp_path / "nothing.json")


def test_truncated_weights_are_refused(tmp_path):
    _, meta, weights = _saved(tmp_path)
    data = weights.read_bytes()
    weights.write_bytes(data[: len(data) // 2])
    with pytest.raises(PolicyLoadError, match=r"p\.safetensors: sha256 does not match"):
        load_policy(meta)
    # without the hash the safetensors reader itself refuses the file
    md = json.loads(meta.read_text())
    del md["weights_sha256"]
    meta.write_text(json.dumps(md))
    with pytest.raises(PolicyLoadError, match=r"p\.safetensors: cannot read safetensors"):
        load_policy(meta)


def test_wrong_shapes_are_refused(tmp_path):
    _, meta, _ = _saved(tmp_path)
    md = json.loads(meta.read_text())
    md["hidden"] = [32, 64]
    meta.write_text(json.dumps(md))
    with pytest.raises(PolicyLoadError, match=r"tensors do not match.*net\.0\.weight"):
        load_policy(meta)


def test_wrong_observation_size_is_refused(tmp_path):
    _, meta, weights = _saved(tmp_path)
    md = json.loads(meta.read_text())
    md["observation"]["names"] = md["observation"]["names"][:3]
    meta.write_text(json.dumps(md))
    with pytest.raises(PolicyLoadError, match=r"p\.json: observation size mismatch"):
        load_policy(meta)
    # a 5-input network behind a 4-component observation definition
    save_policy(Actor(5), tmp_path / "q", {"observation": SPEC.to_dict()})
    md = json.loads((tmp_path / "q.json").read_text())
    md["obs_size"] = 4
    (tmp_path / "q.json").write_text(json.dumps(md))
    with pytest.raises(PolicyLoadError, match=r"q\.safetensors: tensors do not match"):
        load_policy(tmp_path / "q.json")


def test_non_json_metadata_is_refused(tmp_path):
    _, meta, _ = _saved(tmp_path)
    meta.write_text("{not json")
    with pytest.raises(PolicyLoadError, match=r"p\.json: metadata is not valid JSON"):
        load_policy(meta)


def test_non_finite_state_gives_no_command_and_a_reason():
    ctrl = DDPGController(Actor(4), SPEC)
    ctrl.reset(np.array([[10.0, 10.0]]), initial_state())
    s = initial_state()
    s[2] = np.nan
    assert ctrl.act(s, 0.3) is None
    assert "non-finite" in ctrl.last_reason and "[2]" in ctrl.last_reason
    cmd = ctrl.act(initial_state(), 0.3)
    assert cmd is not None and abs(cmd) <= math.radians(35.0) and ctrl.last_reason == ""


def test_shipped_policy_loads_and_reaches_quadrant_1():
    path = default_policy_path()
    ctrl = DDPGController.from_file()
    assert ctrl.name == "ddpg" and ctrl.source == str(path)
    md = ctrl.metadata
    for key in ("observation", "config", "git_commit", "controller", "action_scale_rad"):
        assert key in md
    res = run_closed_loop("quadrant_1", ctrl)
    assert res.termination == "finished" and res.metrics["completed"]
    assert np.hypot(res.x_L[-1] - 10.0, res.y_L[-1] - 10.0) <= 1.0


@pytest.mark.parametrize("hidden, problem", [
    ([-5, 64], r"each hidden width must be an integer in \[1, 4096\], got '-5'"),
    ([20000, 20000], r"each hidden width must be an integer in \[1, 4096\]"),
    ([4096, 4096, 4096], r"\d+ parameters, over the limit of 4000000"),
    ("64", r"hidden must be a list"),
    ([64.5], r"each hidden width must be an integer"),
])
def test_network_shapes_outside_sane_bounds_are_refused_before_allocation(tmp_path, hidden,
                                                                           problem,
                                                                           monkeypatch):
    from kcs_drl_agent import policy

    _, meta, _ = _saved(tmp_path)
    md = json.loads(meta.read_text())
    md["hidden"] = hidden
    meta.write_text(json.dumps(md))

    def no_network(*args, **kwargs):
        raise AssertionError("a network was allocated before the shapes were checked")
    monkeypatch.setattr(policy, "Actor", no_network)
    with pytest.raises(PolicyLoadError, match=r"p\.json: bad network description: " + problem):
        load_policy(meta)


def test_deeply_nested_or_oversized_metadata_is_refused(tmp_path):
    from kcs_drl_agent import policy

    _, meta, _ = _saved(tmp_path)
    meta.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(PolicyLoadError, match=r"p\.json: metadata JSON nested too deeply"):
        load_policy(meta)
    meta.write_text(" " * (policy.MAX_METADATA_BYTES + 1))
    with pytest.raises(PolicyLoadError, match=r"p\.json: \d+ bytes, over the limit"):
        load_policy(meta)


@pytest.mark.slow
def test_agent_exits_2_for_a_negative_hidden_size(tmp_path):
    import subprocess
    import sys

    _, meta, _ = _saved(tmp_path)
    md = json.loads(meta.read_text())
    md["hidden"] = [-5, 64]
    meta.write_text(json.dumps(md))
    code = ("import sys; from kcs_drl_agent.agent_node import main; "
            "sys.exit(main(['--ros-args', '-p', 'model:=' + sys.argv[1]]))")
    out = subprocess.run([sys.executable, "-c", code, str(meta)], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    assert "invalid parameter 'model'" in out.stderr and "hidden width" in out.stderr
    assert "Traceback" not in out.stderr
