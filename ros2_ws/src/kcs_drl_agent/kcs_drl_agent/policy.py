"""DDPG actor network and its weights file (safetensors + JSON metadata); no rclpy.

The actor maps the scaled observation (see :mod:`kcs_drl_agent.observation`) to a normalised
rudder command a in [-1, 1] through a tanh squashing layer; the command in radians is
``a * action_scale_rad`` (action_scale_rad = 35 deg, paper section 4.2). The scale is stored
with the weights (a buffer) and in the metadata, so a file is self-describing.

A shipped policy is two files side by side: ``<name>.safetensors`` (tensors only, no pickle)
and ``<name>.json`` (observation definition and scaling, action scale, network shape, the
training config, git commit, sha256 of the weights file and evaluation figures).
Anything missing, truncated or inconsistent raises :class:`PolicyLoadError` naming the file.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any, Sequence

import torch
from torch import nn

POLICY_FORMAT = "kcs_ddpg_actor/1"
_ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}


class PolicyLoadError(RuntimeError):
    """A policy file is missing, truncated, or does not match its metadata."""


def _mlp(in_size: int, hidden: Sequence[int], out_size: int, activation: str) -> nn.Sequential:
    if activation not in _ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(_ACTIVATIONS)}, got {activation!r}")
    layers: list[nn.Module] = []
    size = in_size
    for width in hidden:
        layers += [nn.Linear(size, int(width)), _ACTIVATIONS[activation]()]
        size = int(width)
    layers.append(nn.Linear(size, out_size))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy mu(s): scaled observation -> normalised rudder command in [-1, 1].

    ``forward_preact`` gives the pre-tanh output (used for the saturation penalty and the
    lock diagnostics of the trainer); ``forward`` = tanh(preact).
    """

    def __init__(self, obs_size: int, hidden: Sequence[int] = (64, 64),
                 activation: str = "tanh", action_scale_rad: float = math.radians(35.0)):
        super().__init__()
        if obs_size < 1:
            raise ValueError(f"obs_size must be >= 1, got {obs_size}")
        if not (action_scale_rad > 0.0 and math.isfinite(action_scale_rad)):
            raise ValueError(f"action_scale_rad must be positive, got {action_scale_rad}")
        self.obs_size = int(obs_size)
        self.hidden = tuple(int(h) for h in hidden)
        self.activation = activation
        self.net = _mlp(self.obs_size, self.hidden, 1, activation)
        self.register_buffer("action_scale_rad", torch.tensor([float(action_scale_rad)]))

    def forward_preact(self, obs: torch.Tensor) -> torch.Tensor:
        """Pre-tanh output, shape (B, 1)."""
        return self.net(obs)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Normalised action in [-1, 1], shape (B, 1)."""
        return torch.tanh(self.net(obs))


class Critic(nn.Module):
    """Q(s, a) on the scaled observation and the normalised action (a in [-1, 1])."""

    def __init__(self, obs_size: int, hidden: Sequence[int] = (64, 64), activation: str = "tanh"):
        super().__init__()
        self.net = _mlp(int(obs_size) + 1, hidden, 1, activation)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q value, shape (B, 1)."""
        return self.net(torch.cat([obs, action], dim=-1))


def _paths(path: str | Path) -> tuple[Path, Path]:
    """(weights, metadata) paths from either file name or the common stem."""
    p = Path(path)
    if p.suffix in (".safetensors", ".json"):
        p = p.with_suffix("")
    return p.with_suffix(".safetensors"), p.with_suffix(".json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_policy(actor: Actor, path: str | Path, metadata: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``<stem>.safetensors`` and ``<stem>.json``; return both paths.

    ``metadata`` must hold at least ``observation`` (the dict of
    :meth:`ObservationSpec.to_dict`); the network shape, action scale, format and sha256 are
    filled in here.
    """
    from safetensors.torch import save_file

    if "observation" not in metadata:
        raise ValueError("metadata needs an 'observation' entry (ObservationSpec.to_dict())")
    weights_path, meta_path = _paths(path)
    weights_path.parent.mkdir(parents=True, exist_ok=True)
    tensors = {k: v.detach().cpu().contiguous().clone() for k, v in actor.state_dict().items()}
    save_file(tensors, str(weights_path), metadata={"format": POLICY_FORMAT})
    meta = dict(metadata)
    meta.update({
        "format": POLICY_FORMAT,
        "weights_file": weights_path.name,
        "weights_sha256": _sha256(weights_path),
        "obs_size": actor.obs_size,
        "hidden": list(actor.hidden),
        "activation": actor.activation,
        "action_scale_rad": float(actor.action_scale_rad.item()),
        "tensor_shapes": {k: list(v.shape) for k, v in tensors.items()},
    })
    meta_path.write_text(json.dumps(meta, indent=2, sort_keys=False) + "\n")
    return weights_path, meta_path


#: Sane bounds on a policy file, checked before anything is allocated or parsed further.
MAX_METADATA_BYTES = 4 * 1024 * 1024
MAX_WEIGHTS_BYTES = 64 * 1024 * 1024
MAX_OBS_SIZE = 1024
MAX_HIDDEN_LAYERS = 8
MAX_HIDDEN_WIDTH = 4096
MAX_PARAMETERS = 4_000_000


def load_policy(path: str | Path) -> tuple[Actor, dict[str, Any]]:
    """Load an actor and its metadata; raise :class:`PolicyLoadError` on any problem.

    Checks, in this order and before any network is allocated: both files exist and are within
    their size limits; the JSON parses (nesting included) and names this format; the network
    description is within the sane bounds above; the weights file hash matches (truncation,
    swapped file); the tensors in the file's header are exactly the ones a network of the
    declared shape has; then the tensors are read and must be finite.
    """
    weights_path, meta_path = _paths(path)
    meta = _read_metadata(meta_path, weights_path)
    want = _network_shapes(meta, meta_path)
    expected_sha = meta.get("weights_sha256")
    if expected_sha is not None and _sha256(weights_path) != expected_sha:
        raise PolicyLoadError(
            f"{weights_path}: sha256 does not match {meta_path.name} (file truncated, "
            "modified or from another policy)")
    tensors = _read_tensors(weights_path, want, meta)
    actor = Actor(int(meta["obs_size"]), meta["hidden"], meta["activation"],
                  float(meta["action_scale_rad"]))
    actor.load_state_dict(tensors)
    if abs(float(actor.action_scale_rad.item()) - float(meta["action_scale_rad"])) > 1e-6:
        raise PolicyLoadError(f"{weights_path}: action scale differs from {meta_path.name}")
    actor.eval()
    return actor, meta


def _read_metadata(meta_path: Path, weights_path: Path) -> dict[str, Any]:
    """The metadata dict, after the existence, size, JSON and format checks."""
    for p, limit in ((meta_path, MAX_METADATA_BYTES), (weights_path, MAX_WEIGHTS_BYTES)):
        if not p.is_file():
            raise PolicyLoadError(f"policy file missing: {p}")
        if p.stat().st_size > limit:
            raise PolicyLoadError(f"{p}: {p.stat().st_size} bytes, over the limit of {limit} "
                                  "bytes for a policy file")
    try:
        meta = json.loads(meta_path.read_text())
    except RecursionError:
        raise PolicyLoadError(f"{meta_path}: metadata JSON nested too deeply") from None
    except (OSError, ValueError) as exc:
        raise PolicyLoadError(f"{meta_path}: metadata is not valid JSON ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != POLICY_FORMAT:
        raise PolicyLoadError(f"{meta_path}: not a {POLICY_FORMAT} metadata file")
    for key in ("obs_size", "hidden", "activation", "action_scale_rad", "observation"):
        if key not in meta:
            raise PolicyLoadError(f"{meta_path}: metadata lacks '{key}'")
    return meta


def _bounded_int(value: Any, low: int, high: int, what: str, meta_path: Path) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise PolicyLoadError(f"{meta_path}: bad network description: {what} must be an "
                              f"integer in [{low}, {high}], got {str(value)[:40]!r}")
    return value


def _network_shapes(meta: dict[str, Any], meta_path: Path) -> dict[str, tuple[int, ...]]:
    """The tensor shapes of the declared actor, computed (nothing allocated); the sizes must
    be within the sane bounds and agree with the observation definition."""
    obs_size = _bounded_int(meta["obs_size"], 1, MAX_OBS_SIZE, "obs_size", meta_path)
    hidden = meta["hidden"]
    if not isinstance(hidden, list) or not 0 <= len(hidden) <= MAX_HIDDEN_LAYERS:
        raise PolicyLoadError(f"{meta_path}: bad network description: hidden must be a list "
                              f"of at most {MAX_HIDDEN_LAYERS} layer widths")
    widths = [_bounded_int(w, 1, MAX_HIDDEN_WIDTH, "each hidden width", meta_path)
              for w in hidden]
    if meta["activation"] not in _ACTIVATIONS:
        raise PolicyLoadError(f"{meta_path}: bad network description: activation must be one "
                              f"of {sorted(_ACTIVATIONS)}")
    scale = meta["action_scale_rad"]
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) \
            or not (math.isfinite(scale) and scale > 0.0):
        raise PolicyLoadError(f"{meta_path}: bad network description: action_scale_rad must "
                              "be a positive number")
    obs_def = meta["observation"]
    names = obs_def.get("names") if isinstance(obs_def, dict) else None
    if not isinstance(names, list) or len(names) != obs_size:
        raise PolicyLoadError(
            f"{meta_path}: observation size mismatch: obs_size={obs_size} but the "
            f"observation definition has {len(names) if isinstance(names, list) else 0} "
            "entries")
    shapes: dict[str, tuple[int, ...]] = {}
    size = obs_size
    for i, width in enumerate(widths + [1]):
        shapes[f"net.{2 * i}.weight"], shapes[f"net.{2 * i}.bias"] = (width, size), (width,)
        size = width
    shapes["action_scale_rad"] = (1,)
    total = sum(math.prod(v) for v in shapes.values())
    if total > MAX_PARAMETERS:
        raise PolicyLoadError(f"{meta_path}: bad network description: {total} parameters, "
                              f"over the limit of {MAX_PARAMETERS}")
    return shapes


def _read_tensors(weights_path: Path, want: dict[str, tuple[int, ...]],
                  meta: dict[str, Any]) -> dict[str, torch.Tensor]:
    """The file's tensors, once its header's shapes equal ``want``; all must be finite."""
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(weights_path), framework="pt") as f:
            got = {k: tuple(f.get_slice(k).get_shape()) for k in f.keys()}
            if got == want:
                tensors = {k: f.get_tensor(k) for k in f.keys()}
    except (SafetensorError, OSError, ValueError, RuntimeError) as exc:
        raise PolicyLoadError(f"{weights_path}: cannot read safetensors ({exc})") from exc
    if want != got:
        missing = sorted(set(want) - set(got))
        extra = sorted(set(got) - set(want))
        wrong = sorted(k for k in set(want) & set(got) if want[k] != got[k])
        detail = "; ".join(
            s for s in (f"missing {missing}" if missing else "",
                        f"unexpected {extra}" if extra else "",
                        ", ".join(f"{k}: file {got[k]} vs expected {want[k]}" for k in wrong))
            if s)
        raise PolicyLoadError(f"{weights_path}: tensors do not match the metadata network "
                              f"(obs_size={meta['obs_size']}, hidden={meta['hidden']}): {detail}")
    for k, v in tensors.items():
        if not torch.isfinite(v).all():
            raise PolicyLoadError(f"{weights_path}: tensor '{k}' holds non-finite values")
    return tensors
