"""Sweeps on Ray (training/sweep.py): file checks, an embedded-Ray sweep, resume, failures."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from training.sweep import SweepError, load_sweep
from training.train import REPO_ROOT

_TINY = {"num_envs": 8, "log_interval_steps": 320, "checkpoint_interval_steps": 0,
         "ddpg.learning_starts": 64, "total_steps": 960}


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.slow
@pytest.mark.parametrize("text, field", [
    ("base: training/configs/ddpg_paper.yaml\nseeds: [0]\nsedes: [1]\n", "field 'sedes': unknown key"),
    ("base: training/configs/ddpg_paper.yaml\nseeds: [0]\ngrid: {}\n", "field 'grid': Dictionary should have at least 1 item"),
    ("base: training/configs/ddpg_paper.yaml\nseeds: [0]\ngrid: {env.goal_reward: []}\n",
     "field 'grid.env.goal_reward': List should have at least 1 item"),
    ("base: training/configs/ddpg_paper.yaml\nseeds: [0, one]\n", r"field 'seeds\[1\]': must be an integer, got 'one'"),
    ("base: training/configs/ddpg_paper.yaml\nseeds: []\n", "field 'seeds': List should have at least 1 item"),
    ("base: training/configs/ddpg_paper.yaml\nseeds: [0]\nset: {env.goal_rewrd: 1}\n",
     "field 'set.env.goal_rewrd': unknown config key"),
    ("base: training/configs/ddpg_paper.yaml\nseeds: [0]\nconfigs: [{name: a, set: {ddpg.gamma: 1.5}}]\n",
     r"config a: field 'ddpg': .*gamma"),
    ("base: training/configs/nope.yaml\nseeds: [0]\n", "field 'base': .*nope.yaml.*cannot read"),
])
def test_bad_sweep_file_is_refused_with_the_field_named(tmp_path, text, field):
    p = _write(tmp_path, text)
    with pytest.raises(SweepError, match=field) as exc:
        load_sweep(p)
    assert str(p) in str(exc.value)
    out = subprocess.run([sys.executable, "-m", "training.sweep", str(p), "--out",
                          str(tmp_path / "out")], cwd=REPO_ROOT, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and "sweep refused" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "out").exists()          # refused before any trial started


def test_grid_times_configs_times_seeds():
    sw = load_sweep(REPO_ROOT / "training/sweeps/three_seeds.yaml")
    assert [t.seeds for t in sw.trials] == [[0, 1], [2]]
    assert sw.trials[0].config["env"]["cross_track_penalty"] == 1.0


def _stat_fields(pid: int) -> list[str]:
    """/proc/<pid>/stat after the command name: [state, ppid, ...] (field 3 of proc(5) on)."""
    return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()


def _process_tree(root_pid: int) -> set[int]:
    """root_pid and every process below it, now."""
    parent = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int(_stat_fields(int(d.name))[1])
            except (OSError, IndexError, ValueError):
                pass
    tree, grew = {root_pid}, True
    while grew:
        new = {p for p, pp in parent.items() if pp in tree} - tree
        tree |= new
        grew = bool(new)
    return tree


def _ray_worker_niceness(tree: set[int]) -> dict[int, int]:
    """pid -> niceness of the Ray workers (command line ``ray::...``) in the tree."""
    out = {}
    for pid in tree:
        try:
            cmd = (Path("/proc") / str(pid) / "cmdline").read_bytes()
            if cmd.startswith(b"ray::"):
                out[pid] = int(_stat_fields(pid)[16])         # field 19: nice
        except (OSError, IndexError, ValueError):
            pass
    return out


def _listening_sockets_of_tree(tree: set[int]) -> list[str]:
    """Local addresses of the TCP sockets listening in the processes of tree."""
    inodes = set()
    for pid in tree:
        try:
            for fd in (Path("/proc") / str(pid) / "fd").iterdir():
                link = os.readlink(fd)
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            pass
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and f[9] in inodes:           # LISTEN
                out.append(f[1])
    return out


def _is_loopback(hex_addr: str) -> bool:
    ip = hex_addr.split(":")[0]
    if len(ip) == 8:                                      # IPv4, little-endian
        return ip.endswith("7F")
    return ip in ("00000000000000000000000001000000",          # ::1
                  "0000000000000000FFFF00000100007F")          # ::ffff:127.0.0.1


# The suite's 300 s per test is less than this test's own deadlines (first run 400 s, its
# interrupt 180 s, the resumed run 600 s), which name what was slow with the sweep's stderr.
# It takes about 1 min quiet, with one core busy and (its trials at niceness 0) with both
# cores busy; with Ray's default nice 15 for the trials, both cores busy took 6-7 min.
@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_sweep_on_embedded_ray_resumes_and_reports_failures(tmp_path):
    tiny = ", ".join(f"{k}: {v}" for k, v in _TINY.items())
    p = _write(tmp_path, f"""name: t
base: training/configs/ddpg_paper.yaml
seeds: [0, 1]
set: {{{tiny}}}
configs:
  - name: paper
  - name: slow
    set: {{env.cross_track_penalty: 0.0, total_steps: 24000, checkpoint_interval_steps: 4000}}
  - name: locks
    set: {{stop_on_lock: true, lock_check_after_steps: 0, lock_saturation_frac: 0.0,
          env.max_steps: 10}}
""")
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "training.sweep", str(p), "--out", str(out), "--num-cpus", "2"]
    own_niceness, sockets, workers, done_before = _run_and_interrupt(cmd, out)
    assert sockets and all(_is_loopback(a) for a in sockets), sockets
    # the trials run at the sweep command's own priority, not Ray's nice 15 (training/sweep.py)
    assert workers and set(workers.values()) == {own_niceness}, (own_niceness, workers)
    assert "paper_s0" in done_before and not (out / "trials" / "locks_s0").exists()
    second = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True, timeout=600)
    assert second.returncode == 1, second.stderr[-3000:]    # the 'locks' trials failed
    _assert_resumed_sweep(out, done_before)


def _run_and_interrupt(cmd: list, out: Path) -> tuple:
    """Start the sweep, watch its process tree until the 'slow' trial logs, then Ctrl-C it.

    Returns (the sweep's niceness, the listening sockets and the Ray workers' niceness seen
    meanwhile, {finished trial: its summary's mtime_ns})."""
    first = subprocess.Popen(cmd, cwd=REPO_ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)
    sockets, workers = [], {}
    try:
        own_niceness = int(_stat_fields(first.pid)[16])
        deadline = time.monotonic() + 400
        while not (out / "trials" / "slow_s0" / "log.csv").exists():
            assert first.poll() is None and time.monotonic() < deadline, first.stderr.read()
            tree = _process_tree(first.pid)
            sockets += _listening_sockets_of_tree(tree)
            workers.update(_ray_worker_niceness(tree))
            time.sleep(0.5)
        sockets += _listening_sockets_of_tree(_process_tree(first.pid))
        done_before = {d.name: (d / "summary.json").stat().st_mtime_ns
                       for d in (out / "trials").iterdir() if (d / "summary.json").exists()}
        first.send_signal(signal.SIGINT)                 # interrupt the sweep mid-way
        first.wait(timeout=180)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    return own_niceness, sockets, workers, done_before


def _assert_resumed_sweep(out: Path, done_before: dict) -> None:
    """The resumed sweep's results: every trial accounted for, the finished ones not re-run."""
    res = json.loads((out / "sweep.json").read_text())
    rows = {(r["config"], r["seed"]): r for r in res["seeds"]}
    assert set(rows) == {(c, s) for c in ("paper", "slow", "locks") for s in (0, 1)}
    for c in ("paper", "slow"):
        for s in (0, 1):
            assert rows[(c, s)]["status"] == "completed"
            assert (out / "trials" / f"{c}_s{s}" / "policy_final.safetensors").is_file()
            assert (out / "trials" / f"{c}_s{s}" / "config.yaml").is_file()
    assert rows[("slow", 0)]["env_steps"] == 24000
    for s in (0, 1):
        assert rows[("locks", s)]["status"] == "failed"
        assert "stopped_lock" in rows[("locks", s)]["reason"]
    for name, mtime in done_before.items():             # finished trials were not re-run
        assert (out / "trials" / name / "summary.json").stat().st_mtime_ns == mtime
    md = (out / "sweep.md").read_text()
    assert md.count("| paper | ") == 3 and "stopped_lock" in md      # summary + 2 seeds
    assert (out / "sweep.png").stat().st_size > 1000
    assert res["configs"]["paper"]["completed"] == "2/2"
    assert res["configs"]["locks"]["completed"] == "0/2"
