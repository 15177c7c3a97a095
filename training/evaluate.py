"""Evaluate PD-ILOS ("pd"), tuned PD-ILOS ("pd_tuned") and DDPG ("ddpg") on the paper's cases.

    python -m training.evaluate [--json] [--policy PATH] [--pd-tuned PD_TUNED_YAML]
        [--episodes 200] [--controllers pd pd_tuned ddpg [ddpg_rich] [pd_wheelover]]
        [--write-metadata] [--rich-policy PATH] [--test-paths 20] [--scenario-files A.yaml B.yaml ...]
        [--sea-states NAME... | none] [--sea-plot PNG] [--no-faults]

``pd_wheelover`` (optional, in ``--controllers``): PD-ILOS passing each waypoint at its
wheel-over distance, tuned on the validation paths (training/configs/pd_wheelover.yaml).
``nmpc`` (optional): the NMPC path follower (``kcs_nmpc``). ``preview`` (optional): the
shipped preview policy (``kcs_drl_agent/models/preview.json``, the best preview-observation
policy on the validation paths). ``--policy`` takes a file or a shipped name
(``sac_paper``, ``groups/sac_preview_s1``) for ``ddpg``.

In-process (``kcs_guidance.runner.run_closed_loop``, metrics of ``kcs_guidance.metrics``):
quadrant_1..quadrant_4 (single waypoints, calm), ellipse and eight, calm and wind (the wind
of the scenario files ``kcs_guidance/scenarios/*_wind.yaml``). Plus the DDPG success rate on
``--episodes`` random single-waypoint episodes of the training MDP (seeded, deterministic
actor; success = entering 0.5 L of the goal within 160 steps).

Beyond the paper's cases: ``test_paths``, every controller on ``--test-paths`` seeded random
multi-waypoint paths drawn like the validation paths but with another seed (held out from
checkpoint selection and PD tuning). ``ddpg_rich`` (optional, ``--rich-policy FILE``) is a
variant with a richer observation trained on multi-waypoint paths; none is shipped.

``--scenario-files``: instead of the paper's cases, every controller on each scenario file
(``cases`` only, one row per scenario and controller, ``training.benchmark.scenario_file_cases``).
The held-out benchmark with the Pareto plot is ``python -m training.benchmark``.

``sea_states`` (``training.robustness``): every controller on the ellipse, the eight
and the held-out test paths in every named sea state of ``kcs_sim/sea_states.yaml`` (or those
of ``--sea-states``; ``none`` skips it); ``--sea-plot PNG`` draws the error against sea state.

``faults`` (``training.faults``, the same code as ``python -m training.faults``):
PD-ILOS and DDPG under command latency 0/1/3 steps and 10 % dropped commands (seeds 0, 1, 2),
hold limit 3 steps, on quadrant_1, ellipse_calm, eight_calm; ``--no-faults`` skips it.

``--write-metadata`` stores the figures in the policy's JSON (``evaluation``); the weights and
their sha256 are untouched.
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.evaluate", file=sys.stderr)
    sys.exit(2)

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Optional

import torch
import yaml

from kcs_drl_agent.controller import DDPGController, default_policy_path, resolve_policy
from kcs_drl_agent.policy import PolicyLoadError
from kcs_guidance.controllers import PDILOSConfig, PDILOSController
from kcs_guidance.paths import load_scenario
from kcs_guidance.runner import run_closed_loop
from training.evaluation.validation import mdp_success_rate, random_paths, run_paths

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PD_TUNED = REPO_ROOT / "training" / "configs" / "pd_tuned.yaml"
DEFAULT_PD_WHEELOVER = REPO_ROOT / "training" / "configs" / "pd_wheelover.yaml"
CASES = ([(f"quadrant_{q}", "calm", f"quadrant_{q}") for q in (1, 2, 3, 4)]
         + [(p, w, f"{p}_{w}") for p in ("ellipse", "eight") for w in ("calm", "wind")])
METRIC_KEYS = ("completed", "rms_cte_L", "max_cte_L", "mean_abs_rudder_deg",
               "rudder_rate_rms_deg_s", "time_s")
#: the shipped name of the preview controller's policy (training.ship_policy --name preview)
PREVIEW_POLICY = "preview"
RANDOM_EPISODES_SEED = 777
TEST_PATHS_SEED = 4242           # held out: validation paths use ValidationConfig.seed


def load_pd_tuned(path: str | Path) -> PDILOSConfig:
    """PDILOSConfig from the YAML written by tune_pd.py (key ``pd_ilos``)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
        return PDILOSConfig(**data["pd_ilos"])
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        raise SystemExit(f"{p}: cannot read the tuned PD-ILOS config ({exc}); run "
                         "python -m training.tune_pd first") from exc


def named_pd(cfg: PDILOSConfig, name: str):
    """Zero-argument factory of a PD-ILOS controller with ``cfg``, reporting as ``name``."""
    def make():
        c = PDILOSController(cfg)
        c.name = name
        return c
    return make


def _policy_factory(path: Optional[Path], name: str):
    """A factory of fresh controllers of the policy file ``path`` (None: the default one),
    each named ``name`` in the cases."""
    proto = DDPGController.from_file(path)

    def make():
        c = DDPGController(proto.actor, proto.spec, proto.metadata)
        c.name = name
        return c
    return make


def make_factories(policy: Optional[str], pd_tuned: Optional[str], names: list[str],
                   rich_policy: Optional[str] = None):
    """name -> zero-argument factory of a fresh controller."""
    out = {}
    if "pd" in names:
        out["pd"] = PDILOSController
    if "pd_tuned" in names:
        out["pd_tuned"] = named_pd(load_pd_tuned(pd_tuned or DEFAULT_PD_TUNED), "pd_tuned")
    if "pd_wheelover" in names:
        out["pd_wheelover"] = named_pd(load_pd_tuned(DEFAULT_PD_WHEELOVER), "pd_wheelover")
    if "nmpc" in names:
        from kcs_nmpc.nmpc import NMPCController   # casadi loads only when it is asked for
        out["nmpc"] = NMPCController
    if "ddpg" in names:
        out["ddpg"] = _policy_factory(resolve_policy(policy) if policy else None, "ddpg")
    if "preview" in names:
        out["preview"] = _policy_factory(resolve_policy(PREVIEW_POLICY), "preview")
    if "ddpg_rich" in names:
        if rich_policy is None:  # no such policy is shipped: the user names the file
            raise ValueError("controller 'ddpg_rich' needs --rich-policy FILE (a policy .json)")
        rich = DDPGController.from_file(rich_policy)

        def _rich():
            c = DDPGController(rich.actor, rich.spec, rich.metadata)
            c.name = "ddpg_rich"
            return c
        out["ddpg_rich"] = _rich
    return out


def evaluate(policy: Optional[str] = None, pd_tuned: Optional[str] = None,
             controllers: tuple[str, ...] = ("pd", "pd_tuned", "ddpg"), episodes: int = 200,
             rich_policy: Optional[str] = None, test_paths: int = 20,
             sea_states: Optional[tuple[str, ...]] = None,
             faults: bool = True) -> dict[str, Any]:
    """The evaluation dict printed by ``--json``."""
    torch.set_num_threads(1)
    factories = make_factories(policy, pd_tuned, list(controllers), rich_policy)
    cases = []
    for path, wind, scen in CASES:
        sc = load_scenario(scen)
        for name in controllers:
            res = run_closed_loop(sc, factories[name]())
            row = {"path": path, "wind": wind, "controller": name}
            for k in METRIC_KEYS:
                v = res.metrics.get(k)
                row[k] = (None if isinstance(v, float) and not math.isfinite(v) else v)
            row["termination"] = res.termination
            cases.append(row)
    out: dict[str, Any] = {"cases": cases}
    for name in ("ddpg", "ddpg_rich"):
        if name not in factories:
            continue
        proto = factories[name]()
        sr = single_waypoint_success(proto, episodes)
        entry = {"episodes": episodes, "success_rate": sr["success_rate"],
                 "missed_rate": sr["missed_rate"], "controller": name,
                 "seed": RANDOM_EPISODES_SEED}
        if name == "ddpg":
            out["random_waypoints"] = entry
            out["policy"] = str(policy or default_policy_path())
        else:
            out["random_waypoints_rich"] = entry
    if test_paths > 0:
        from training.config import ValidationConfig
        v = ValidationConfig()
        scen = random_paths(TEST_PATHS_SEED, test_paths, v.n_waypoints, v.segment_min_L,
                            v.segment_max_L, v.max_turn_deg, prefix="test")
        out["test_paths"] = {"n_paths": test_paths, "seed": TEST_PATHS_SEED, "controllers": {}}
        for name in controllers:
            r = run_paths(factories[name], scen)
            out["test_paths"]["controllers"][name] = {
                k: r[k] for k in ("n_completed", "rms_cte_L", "max_cte_L",
                                  "mean_abs_rudder_deg", "rudder_rate_rms_deg_s")}
    out["ratios"] = ratios(cases)
    if sea_states != ("none",):
        from training.robustness import robustness
        out["sea_states"] = robustness(factories, scen if test_paths > 0 else [], sea_states)
    if faults:
        from training.faults import fault_table
        out["faults"] = fault_table(policy=policy)
    return out


def single_waypoint_success(ctrl: DDPGController, episodes: int) -> dict[str, float]:
    """Success rate of a DDPG actor on the paper's MDP (one random waypoint, 160 steps)."""
    import dataclasses

    from training.config import config_from_dict
    # the env section only: the policy's other sections may hold keys of an older learner
    env_cfg = config_from_dict({"env": ctrl.metadata.get("config", {}).get("env", {})}).env
    env_cfg = dataclasses.replace(env_cfg, episode_waypoints=1, max_steps=160,
                                  cross_track_penalty=0.0, distance_reward_to="waypoint")
    return mdp_success_rate(ctrl.actor, env_cfg, episodes, seed=RANDOM_EPISODES_SEED)


def ratios(cases: list[dict]) -> dict[str, Any]:
    """RMS cte of ddpg / pd (and pd_tuned / pd, ddpg / pd_tuned) on ellipse and eight."""
    idx = {(c["path"], c["wind"], c["controller"]): c for c in cases}
    out = {}
    for path in ("ellipse", "eight"):
        for wind in ("calm", "wind"):
            for a, b in (("ddpg", "pd"), ("pd_tuned", "pd"), ("ddpg", "pd_tuned"),
                         ("ddpg_rich", "pd_tuned"), ("pd_wheelover", "pd_tuned")):
                ca, cb = idx.get((path, wind, a)), idx.get((path, wind, b))
                if ca and cb and ca["rms_cte_L"] and cb["rms_cte_L"]:
                    ratio = ca["rms_cte_L"] / cb["rms_cte_L"]
                    out[f"{path}_{wind}_{a}_over_{b}"] = round(ratio, 4)
    return out


def _table(result: dict) -> str:
    lines = ["| path | wind | controller | completed | rms cte [L] | max cte [L] | "
             "mean abs rudder [deg] | rudder rate rms [deg/s] | time [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in result["cases"]:
        f = (lambda v, fmt: "-" if v is None else fmt.format(v))
        lines.append(f"| {c['path']} | {c['wind']} | {c['controller']} | {c['completed']} | "
                     f"{f(c['rms_cte_L'], '{:.3f}')} | {f(c['max_cte_L'], '{:.3f}')} | "
                     f"{f(c['mean_abs_rudder_deg'], '{:.2f}')} | "
                     f"{f(c['rudder_rate_rms_deg_s'], '{:.3f}')} | {f(c['time_s'], '{:.0f}')} |")
    for key in ("random_waypoints", "random_waypoints_rich"):
        if key in result:
            rw = result[key]
            lines.append(f"\n{rw['controller']} random single waypoints: "
                         f"{100 * rw['success_rate']:.1f} % of {rw['episodes']} episodes")
    if "test_paths" in result:
        tp = result["test_paths"]
        lines.append(f"\nheld-out random paths ({tp['n_paths']}, seed {tp['seed']}):")
        for name, r in tp["controllers"].items():
            lines.append(f"  {name}: completed {r['n_completed']}/{tp['n_paths']}, rms cte "
                         f"{r['rms_cte_L']:.3f} L, max {r['max_cte_L']:.3f} L, mean |rudder| "
                         f"{r['mean_abs_rudder_deg']:.2f} deg, rate rms "
                         f"{r['rudder_rate_rms_deg_s']:.3f} deg/s")
    for k, v in result.get("ratios", {}).items():
        lines.append(f"{k}: {v}")
    if "sea_states" in result:
        from training.robustness import table_text
        for group in ("ellipse", "eight", "test_paths"):
            if result["sea_states"]["n_test_paths"] or group != "test_paths":
                lines += ["", f"sea states, {group}:", table_text(result["sea_states"], group)]
    if "faults" in result:
        from training.faults import table as fault_table_text
        f = result["faults"]
        lines += ["", f"command faults (hold limit {f['hold_limit_steps']} steps, drops: mean "
                  f"over seeds {', '.join(map(str, f['seeds']))}; python -m training.faults):",
                  fault_table_text(f["rows"])]
    return "\n".join(lines)


def _scenario_files_main(args: argparse.Namespace) -> int:
    """``--scenario-files``: the cases of those files only (``--write-metadata`` refused)."""
    from training.benchmark import scenario_file_cases
    if args.write_metadata:
        print("evaluate: --write-metadata stores the paper's cases; not with --scenario-files",
              file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    try:
        factories = make_factories(args.policy, args.pd_tuned, list(args.controllers),
                                   args.rich_policy)
        result = {"cases": scenario_file_cases(args.scenario_files, factories, METRIC_KEYS)}
    except (ValueError, PolicyLoadError) as exc:   # a bad scenario file or policy, named
        print(f"evaluate: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(result, indent=2) if args.json else _table(result))
    return 0


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--policy", default=None, help="policy .json/.safetensors (default shipped)")
    ap.add_argument("--pd-tuned", default=None, help=f"default {DEFAULT_PD_TUNED}")
    ap.add_argument("--controllers", nargs="+", default=["pd", "pd_tuned", "ddpg"])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--rich-policy", default=None,
                    help="policy .json of the 'ddpg_rich' controller (none is shipped)")
    ap.add_argument("--test-paths", type=int, default=20)
    ap.add_argument("--scenario-files", nargs="+", default=None,
                    help="evaluate every controller on these scenario YAML files only")
    ap.add_argument("--sea-states", nargs="+", default=None,
                    help="sea states of kcs_sim/sea_states.yaml (default all; none = skip)")
    ap.add_argument("--sea-plot", default=None, help="PNG of the error against sea state")
    ap.add_argument("--no-faults", action="store_true",
                    help="leave out the command-fault table (training.faults)")
    ap.add_argument("--write-metadata", action="store_true",
                    help="store the figures in the policy's JSON metadata")
    args = ap.parse_args(argv)
    if args.scenario_files:
        return _scenario_files_main(args)
    try:
        result = evaluate(args.policy, args.pd_tuned, tuple(args.controllers), args.episodes,
                          args.rich_policy, args.test_paths,
                          None if args.sea_states is None else tuple(args.sea_states),
                          faults=not args.no_faults)
    except ValueError as exc:  # a bad option or file, named in the message
        print(f"evaluate: {exc}", file=sys.stderr)
        return 2
    if args.write_metadata and "ddpg" in args.controllers:
        meta_path = Path(result["policy"]).with_suffix(".json")
        meta = json.loads(meta_path.read_text())
        meta["evaluation"] = {
            "command": "python -m training.evaluate --write-metadata",
            "cases": [c for c in result["cases"] if c["controller"] == "ddpg"],
            "random_waypoints": result["random_waypoints"], "ratios": result["ratios"],
            "test_paths": result.get("test_paths"),
            "baselines": [c for c in result["cases"] if c["controller"] != "ddpg"]}
        meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    if args.sea_plot and "sea_states" in result:
        from training.robustness import plot
        plot(result["sea_states"], Path(args.sea_plot))
    print(json.dumps(result, indent=2) if args.json else _table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
