"""training/train.py as a user meets it: the progress bar's ETA, and the files --help lists
against the files a short run writes."""
import re

import pytest

from training import train
from training.train import Trainer, eta_s, format_eta
from training_kit import tiny_config


def test_no_eta_before_the_pace_is_measured():
    assert eta_s(16, 0.5, 1000, None) is None            # before the first log row
    assert eta_s(160, 2.0, 1000, (160, 2.0)) is None     # at the mark: nothing timed since


def test_the_eta_is_the_pace_since_the_mark_not_since_the_start():
    # 160 steps in 10 s of start-up, then 100 steps/s: 840 steps left = 8.4 s, not the
    # 840 / (320 / 11.6) = 30 s that the pace from the start would say
    assert eta_s(320, 11.6, 1160, (160, 10.0)) == pytest.approx(8.4)
    assert eta_s(1160, 20.0, 1160, (160, 10.0)) == 0.0   # done
    assert eta_s(2000, 20.0, 1160, None) == 0.0


def test_the_eta_is_shown_as_minutes_or_hours():
    assert format_eta(None) == "?"
    assert format_eta(8.4) == "0:08"
    assert format_eta(125.0) == "2:05"
    assert format_eta(3 * 3600 + 61) == "3:01:01"


def _help_files(section: str) -> list[str]:
    """The ``file`` names of one bullet of the help's 'Writes into the run folder' list."""
    doc = train.__doc__
    bullet = re.search(rf"^- {re.escape(section)}[^:]*:(.*?)(?=^- |^\n)", doc, re.M | re.S).group(1)
    return re.findall(r"``(\w+\.(?:yaml|csv|log|png|json|pt|\*))``", bullet)


def test_a_short_run_writes_the_files_the_help_says_always(tmp_path, capsys):
    """No validation and no checkpoint: every 'always' file, and none of the others."""
    assert train.main(["--total-steps", "320", "--run-dir", str(tmp_path / "r"),
                       "--no-progress", "--config", str(_tiny_yaml(tmp_path))]) == 0
    capsys.readouterr()
    always = _help_files("always")
    assert {"config.yaml", "log.csv", "train.log", "returns_loss.png", "policy_final.*",
            "summary.json"} == set(always)
    for pattern in always:
        assert list((tmp_path / "r").glob(pattern)), pattern
    conditional = _help_files("from the first validation on") + _help_files(
        "with ``checkpoint_interval_steps`` > 0")
    assert {"policy_best.*", "checkpoint.pt"} <= set(conditional)
    for pattern in conditional:
        assert not list((tmp_path / "r").glob(pattern)), pattern
    log = (tmp_path / "r" / "train.log").read_text().splitlines()
    assert "start: ddpg ddpg_paper, from step 0 to 320" in log[0]
    assert "end: completed after" in log[-1]


def _tiny_yaml(tmp_path):
    import yaml
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(tiny_config(total=320).to_dict()))
    return path


def test_a_resumed_run_logs_where_it_starts(tmp_path):
    cfg = tiny_config(total=320)
    cfg.checkpoint_interval_steps = 160
    Trainer(cfg, tmp_path / "r", progress=False).run()
    more = tiny_config(total=480)
    more.checkpoint_interval_steps = 160
    again = Trainer(more, tmp_path / "r", progress=False)
    again.load_checkpoint()
    again.run()
    log = (tmp_path / "r" / "train.log").read_text()
    assert "from step 320 to 480" in log and log.count("end: completed") == 2
