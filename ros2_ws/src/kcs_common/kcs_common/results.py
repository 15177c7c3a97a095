"""Generated results: every command that measures writes its figures to one file of its own.

``write_results(name, figures, command)`` writes ``docs/results/<name>.json``::

    {"name": ..., "command": "python -m kcs_sim.bench --json", "date_utc": "...Z",
     "commit": {"sha": <git HEAD or null>, "dirty": <tracked files changed or null>},
     "machine": {"cpu": ..., "cores": ..., "load_average": [1, 5, 15 min], "platform": ...,
                 "python": ..., "numpy": ...,
                 "torch": ... (only if loaded)},
     "figures": {...}}

so that a figure in the docs carries where, when and from what code it came; the README's
results table is filled from these files (``tools/readme_results.py``), never by hand. The file
is replaced atomically (written beside it, then renamed), so a reader sees the old file or the
new one, never half of one. Pure Python, no rclpy.

Where: ``$KCS_RESULTS_DIR`` if set (the test suite points it at a temporary folder, so that a
test's short run never overwrites a real result), else ``<project root>/docs/results``.
"""
from __future__ import annotations

import json
import math
import os
import platform
import re
import shlex
import subprocess
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

RESULTS_DIR_ENV = 'KCS_RESULTS_DIR'
#: a result name: a file name stem that needs no quoting and cannot leave the folder
NAME_PATTERN = re.compile(r'^[a-z][a-z0-9_]{0,63}$')


class ResultsError(ValueError):
    """A result that cannot be written or read: names the result and the problem."""


def project_root() -> Path:
    """``$KCS_ROOT`` (env.sh sets it), else the folder above this file holding ``ros2_ws``
    (the workspace is built with --symlink-install), else the working directory."""
    if os.environ.get('KCS_ROOT'):
        return Path(os.environ['KCS_ROOT'])
    for parent in Path(__file__).resolve().parents:
        if (parent / 'ros2_ws').is_dir() and (parent / 'docs').is_dir():
            return parent
    return Path.cwd()


def results_dir() -> Path:
    """The folder of the generated results (see the module docstring)."""
    if os.environ.get(RESULTS_DIR_ENV):
        return Path(os.environ[RESULTS_DIR_ENV])
    return project_root() / 'docs' / 'results'


def _cpu_model() -> Optional[str]:
    try:
        text = Path('/proc/cpuinfo').read_text(errors='replace')
    except OSError:
        return platform.processor() or None
    for line in text.splitlines():
        key, _, value = line.partition(':')
        if key.strip() in ('model name', 'Hardware', 'cpu model'):
            return value.strip()
    return platform.processor() or None


def machine() -> Dict[str, Any]:
    """The machine that measured: CPU model, logical cores, the load average at the write
    (1, 5, 15 min: a shared machine's other work slows a timing), OS, and the versions of
    Python, numpy and torch (the latter two only if the measuring process had loaded them)."""
    info: Dict[str, Any] = {'cpu': _cpu_model(), 'cores': os.cpu_count(),
                            'load_average': [round(x, 2) for x in os.getloadavg()],
                            'platform': platform.platform(),
                            'python': platform.python_version()}
    for module in ('numpy', 'torch'):
        if module in sys.modules:
            info[module] = getattr(sys.modules[module], '__version__', None)
    return info


def _git(root: Path, *args: str) -> Optional[str]:
    try:
        done = subprocess.run(['git', '-C', str(root), *args], capture_output=True, text=True,
                              timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def commit(root: Optional[Path] = None) -> Dict[str, Any]:
    """``{"sha": HEAD, "dirty": tracked files differ from HEAD}``; both ``None`` outside git."""
    root = project_root() if root is None else root
    sha = _git(root, 'rev-parse', 'HEAD')
    status = _git(root, 'status', '--porcelain', '--untracked-files=no') if sha else None
    return {'sha': sha, 'dirty': None if status is None else bool(status)}


def command_line(module: str, argv: Optional[Sequence[str]] = None) -> str:
    """``python -m <module> <args>`` as typed; ``argv`` defaults to this process's arguments."""
    args = list(sys.argv[1:] if argv is None else argv)
    return shlex.join(['python', '-m', module, *args])


def _check_name(name: str) -> None:
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise ResultsError(f"result name {name!r}: must match {NAME_PATTERN.pattern} "
                           f"(lower case letters, digits, '_')")


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as the Python numbers and lists they hold (for json.dumps)."""
    for method in ('tolist', 'item'):
        if callable(getattr(value, method, None)):
            return getattr(value, method)()
    raise TypeError(f'Object of type {type(value).__name__} is not JSON serializable')


def write_results(name: str, figures: Dict[str, Any], command: str,
                  directory: Optional[Path] = None) -> Path:
    """Write ``<directory>/<name>.json`` atomically; return its path.

    Raises ResultsError for a bad name, figures that are not a mapping, or figures that JSON
    cannot hold (NaN and infinities included: write ``None`` for a figure not measured).
    """
    _check_name(name)
    if not isinstance(figures, dict):
        raise ResultsError(f"result {name!r}: figures must be a dict, not "
                           f"{type(figures).__name__}")
    doc = {'name': name, 'command': str(command),
           'date_utc': datetime.now(timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ'),
           'commit': commit(), 'machine': machine(), 'figures': figures}
    try:
        text = json.dumps(doc, indent=1, allow_nan=False, default=_plain) + '\n'
    except (TypeError, ValueError) as exc:
        raise ResultsError(f"result {name!r}: figures not JSON: {exc}") from None
    folder = Path(directory) if directory is not None else results_dir()
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f'.{name}.', suffix='.tmp', dir=folder)
    try:
        with os.fdopen(fd, 'w') as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, folder / f'{name}.json')
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return folder / f'{name}.json'


def publish(name: str, figures: Dict[str, Any], command: str) -> Optional[Path]:
    """``write_results`` for a measuring command: says where it wrote (stderr), and turns a
    failed write into a warning, so that the measurement itself is never lost to it."""
    try:
        path = write_results(name, figures, command)
    except (OSError, ResultsError) as exc:
        print(f'results: not written: {exc}', file=sys.stderr)
        return None
    print(f'results: wrote {path}', file=sys.stderr)
    return path


def read_results(name: str, directory: Optional[Path] = None) -> Optional[Dict[str, Any]]:
    """The result file ``name`` as written, or ``None`` if there is none yet."""
    _check_name(name)
    path = (Path(directory) if directory is not None else results_dir()) / f'{name}.json'
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        raise ResultsError(f"result {name!r}: {path} unreadable: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get('figures'), dict):
        raise ResultsError(f"result {name!r}: {path} has no 'figures' mapping")
    return doc


def finite(value: Any) -> Optional[float]:
    """``float(value)`` if finite, else ``None`` (JSON holds no NaN)."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None
