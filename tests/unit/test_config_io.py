"""The one way of reading the YAML files people edit (kcs_common.config_io), and its use by the
scenario loader: size limit before parsing, bounded quotes, field and problem named."""
from __future__ import annotations

import pytest
from pydantic import BaseModel, ConfigDict

from kcs_guidance.paths import MAX_SCENARIO_BYTES, ScenarioError, load_scenario
from kcs_common.config_io import QUOTE_LIMIT, ConfigError, quote, read_yaml_file, validate


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    speed_mps: float
    count: int = 1


class _File(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    section: _Section


def _alias_bomb(levels: int, width: int) -> str:
    """A small YAML text whose ``description``, written out, grows ``width`` times per level."""
    items = ["&a0 [x, x, x, x, x, x, x]"]
    for i in range(1, levels + 1):
        items.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return ("description: [" + ", ".join(items) + "]\n"
            "path: {generator: ellipse}\nstart: {x_L: 14, y_L: 0, psi_deg: 90, u_nd: 1}\n")


def test_quote_is_bounded_and_says_it_cut():
    assert quote(1.5) == "1.5"
    big = [[list(range(100))] * 100] * 100
    text = quote(big)
    assert len(text) <= QUOTE_LIMIT + 40 and "cut" in text


def test_nested_aliases_give_a_short_message_fast(tmp_path):
    p = tmp_path / "bomb.yaml"
    p.write_text(_alias_bomb(7, 7))
    assert p.stat().st_size < 1000
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert info.value.field == "description"
    assert len(str(info.value)) < 400, len(str(info.value))


def test_a_file_nested_thousands_deep_is_refused_naming_the_nesting(tmp_path):
    from kcs_common.config_io import MAX_NESTING

    p = tmp_path / "deep.yaml"
    p.write_text("description: x\npath: {waypoints_L: " + "[" * 5000 + "]" * 5000 + "}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert info.value.field == "<file>"
    assert f"nested more than {MAX_NESTING} levels deep (line 2)" in info.value.problem
    ok = tmp_path / "just.yaml"                      # the limit itself is accepted
    ok.write_text("a: " + "[" * (MAX_NESTING - 1) + "]" * (MAX_NESTING - 1) + "\n")
    assert read_yaml_file(ok)["a"] is not None


@pytest.mark.slow
@pytest.mark.parametrize("command", [
    ["-m", "kcs_experiments.scenario_runner", "--scenario", "{file}", "--out", "{out}"],
    ["-m", "training.evaluate", "--scenario-files", "{file}", "--controllers", "pd"],
])
def test_the_clis_refuse_a_deep_scenario_file_with_exit_2_not_a_traceback(tmp_path, command):
    import subprocess
    import sys
    from pathlib import Path

    p = tmp_path / "deep.yaml"
    p.write_text("path: {waypoints_L: " + "[" * 5000 + "]" * 5000 + "}\n")
    args = [a.format(file=p, out=tmp_path / "run") for a in command]
    res = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120,
                         cwd=Path(__file__).resolve().parents[2])
    assert res.returncode == 2, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and len(res.stderr) < 1000, res.stderr[-2000:]
    assert f"{p}: field '<file>': lists and mappings nested more than" in res.stderr


def test_file_over_the_size_limit_is_refused_before_parsing(tmp_path):
    p = tmp_path / "huge.yaml"
    p.write_text("path: {waypoints_L: [" + ", ".join(["[1.0, 2.0]"] * 120_000) + "]}\n")
    assert p.stat().st_size > MAX_SCENARIO_BYTES
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert info.value.field == "<file>"
    assert f"limit of {MAX_SCENARIO_BYTES} bytes" in info.value.problem


@pytest.mark.parametrize("text, field, words", [
    ("section: {speed_mps: 1.0, cuont: 2}\n", "section.cuont", "unknown key (allowed: speed_mps, count)"),
    ("section: {count: 2}\n", "section.speed_mps", "missing"),
    ("section: {speed_mps: yes}\n", "section.speed_mps", "must be a number"),
    ("section: {speed_mps: 1.0, count: 2.5}\n", "section.count", "must be an integer"),
    ("section: [1, 2]\n", "section", "must be a mapping"),
    ("section: {speed_mps: 1}\nsection: {speed_mps: 2}\n", "<file>", "duplicate key"),
])
def test_validate_names_file_field_problem(tmp_path, text, field, words):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as info:
        validate(_File, read_yaml_file(p), str(p))
    assert (info.value.source, info.value.field) == (str(p), field)
    assert words in info.value.problem


def test_an_integer_passes_for_a_float(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("section: {speed_mps: 3}\n")
    assert validate(_File, read_yaml_file(p), str(p)).section.speed_mps == 3.0
