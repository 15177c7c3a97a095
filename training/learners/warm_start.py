"""Start a learner's actor from a policy file: RL fine-tuning of a cloned policy.

``ddpg.init_actor: PATH`` (a policy's ``.json``, e.g. the behaviour-cloned / DAgger actor of
``python -m training.imitation``), read by ``training.train`` right after the learner is built:

- every seed's actor takes the file's weights; a path holding ``{seed}`` names one file per
  seed (``training/runs/imitation_preview_s{seed}/policy_best.json``: seed k starts from
  clone k). The file's network (obs size, hidden widths,
  activation, action scale), observation definition and action mode must be the run's;
  anything else is refused (:class:`InitActorError`, naming the file and both values);
- SAC's actor has a second output, the log-std head, which a cloned (deterministic) actor
  lacks: its weights start at 0 and its bias at log(noise_sigma_rad / action_scale_rad), a
  state-independent sigma equal (in pre-tanh units) to the Gaussian exploration noise DDPG
  and TD3 add, so SAC explores about the clone as they do; it learns from there. The mean
  head is the clone's output layer, so the deterministic action tanh(mu) is the clone's;
- the critics keep their seeded random start: they know nothing of the clone yet, and an
  actor that follows their gradient at once unlearns it. ``ddpg.actor_warmup_steps``
  gradient steps therefore train only the critics (DDPG: the actor's gradient is zeroed;
  TD3 / SAC: no actor or temperature step) before the actor moves;
- the target networks are copied from the online ones after the load (as at any start).

The MathWorks example of imitating an MPC and then training DDPG from the imitated actor
does the same in outline; Ross, Gordon and Bagnell (AISTATS 2011) for the DAgger part.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import torch
from torch import nn

from kcs_drl_agent.action import ActionSpec
from kcs_drl_agent.observation import ObservationSpec
from kcs_drl_agent.policy import PolicyLoadError, load_policy


class InitActorError(ValueError):
    """``ddpg.init_actor`` names a file that cannot start this run's actor."""


def _check_match(path: Path, actor: Any, meta: dict[str, Any], learner: Any,
                 spec: ObservationSpec, action: ActionSpec) -> None:
    """InitActorError naming both values where the file's actor is not the run's."""
    c = learner.cfg
    want = (learner.obs_size, tuple(c.actor_hidden), c.activation)
    got = (actor.obs_size, tuple(actor.hidden), actor.activation)
    # the file's scale is a float32 buffer
    if want != got or not math.isclose(float(actor.action_scale_rad.item()),
                                       c.action_scale_rad, rel_tol=1e-6):
        raise InitActorError(f"{path}: actor (obs_size, hidden, activation) {got}, action "
                             f"scale {float(actor.action_scale_rad.item()):.6g} rad; the run's "
                             f"{want}, {c.action_scale_rad:.6g} rad")
    try:
        their = ObservationSpec.from_dict(meta["observation"])
        their_action = ActionSpec.from_dict(meta.get("action"))
    except (KeyError, TypeError, ValueError) as exc:
        raise InitActorError(f"{path}: bad observation or action definition ({exc})") from None
    if their != spec:
        raise InitActorError(f"{path}: the policy's observation {their.to_dict()} is not the "
                             f"run's {spec.to_dict()}")
    if their_action.mode != action.mode:
        raise InitActorError(f"{path}: the policy's action mode {their_action.mode!r} is not "
                             f"the run's {action.mode!r}")


def initial_log_std(cfg: Any) -> float:
    """The bias of SAC's log-std head at the start [log of normalised action units]:
    log(noise_sigma_rad / action_scale_rad) of a :class:`training.learners.ddpg.DDPGConfig`."""
    sigma = cfg.noise_sigma_rad / cfg.action_scale_rad
    if not sigma > 0:
        raise InitActorError("ddpg.noise_sigma_rad must be > 0 for SAC's initial log-std")
    return math.log(sigma)


def _load_checked(path: Path, learner: Any, spec: ObservationSpec, action: ActionSpec
                  ) -> tuple[Any, dict[str, Any]]:
    try:
        actor, meta = load_policy(path)
    except PolicyLoadError as exc:
        raise InitActorError(str(exc)) from None
    _check_match(path, actor, meta, learner, spec, action)
    return actor, meta


@torch.no_grad()
def start_actor_from(learner: Any, path: str | Path, spec: ObservationSpec,
                     action: ActionSpec, seeds: Sequence[int] = (0,)) -> dict[str, Any]:
    """Load the policy file ``path`` into every seed's actor of ``learner`` (a DDPGLearner or
    TwinCriticLearner; ``seeds``: its seeds in stack order, which ``{seed}`` in the path
    takes) and copy the targets (module doc). Returns what the log records."""
    if len(seeds) != learner.k:
        raise ValueError(f"{len(seeds)} seeds for a stack of {learner.k}")
    paths = [Path(str(path).replace("{seed}", str(int(s)))) for s in seeds]
    loaded = [_load_checked(p, learner, spec, action) for p in paths]
    params = learner._pa
    extra_outputs = params[-1].shape[-1] - 1          # SAC: the log-std head
    log_std = initial_log_std(learner.cfg) if extra_outputs else None
    for k, (actor, _) in enumerate(loaded):
        linears = [m for m in actor.net if isinstance(m, nn.Linear)]
        for i, lin in enumerate(linears):
            w, b = params[2 * i][k], params[2 * i + 1][k, 0]
            w.zero_()
            b.zero_()
            w[:, :lin.out_features].copy_(lin.weight.t())
            b[:lin.out_features].copy_(lin.bias)
        if extra_outputs:
            params[-1][k, 0, 1:] = log_std
    learner.target.flat.copy_(learner.params.flat)
    shas = [meta.get("weights_sha256") for _, meta in loaded]
    return {"init_actor": str(paths[0]) if len(paths) == 1 else [str(p) for p in paths],
            "weights_sha256": shas[0] if len(shas) == 1 else shas,
            "sac_initial_log_std": log_std}
