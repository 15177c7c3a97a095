"""The held-out benchmark under protocol v2 (docs/benchmark/protocol.md): the verdicts on
hand-made rows, the controller registry, the conditions, the protocol's commit, a small run."""
import subprocess

import pytest

from training.evaluation import protocol_v2 as v2

KINDS = ("sharp_corners", "u_turns", "gentle_curves", "random", "paper")
REF_RMS = {"sharp_corners": 0.9, "u_turns": 0.4, "gentle_curves": 0.1, "random": 0.2,
           "paper": 0.15}


def _row(cond, name, scale=1.0, rudder=5.0, group=None, kind="pd", **per_kind):
    rms = {k: per_kind.get(k, scale * v) for k, v in REF_RMS.items()}
    return {"condition": cond, "controller": name, "group": group or name, "kind": kind,
            "seed": None, "mean_abs_rudder_deg": rudder, "rms_cte_L": sum(rms.values()) / 5,
            "n_completed": 20, "n_completed_v2": 22, "n_paths": 24,
            "by_kind": {k: {"rms_cte_L": v, "mean_abs_rudder_deg": rudder} for k, v in
                        rms.items()}}


def _suite(conds=("calm", "wind"), seed_scale=0.8, seed_rudder=4.9):
    rows = []
    for c in conds:
        rows += [_row(c, "pd_tuned"), _row(c, "pd_wheelover", 0.9, 5.0),
                 _row(c, "nmpc", 0.7, 5.0, kind="classical")]
        rows += [_row(c, f"x_s{k}", seed_scale, seed_rudder, group="x", kind="learned")
                 for k in range(3)]
    cost = {"nmpc": {"median_us": 5000.0}, **{f"x_s{k}": {"median_us": 40.0} for k in range(3)}}
    return rows, cost


def test_moonshot_met_against_the_better_classical_and_its_margins():
    rows, cost = _suite()
    v = v2.verdicts(rows, cost, ["calm", "wind"])
    g = v["moonshot"]["groups"]["x"]
    assert v["moonshot"]["moonshot"] and g["moonshot"] and g["n_seeds"] == 3
    calm = g["conditions"]["calm"]
    assert calm["best"] == "pd_wheelover"                     # 0.9 x pd_tuned
    assert calm["gm_vs_best"] == pytest.approx(0.8 / 0.9)
    assert calm["gm_vs_nmpc"] == pytest.approx(0.8 / 0.7)     # within 1.25
    assert calm["cost_factor"] == pytest.approx(125.0)
    assert calm["rudder_excess_deg"] == pytest.approx(-0.1)
    assert rows[0]["v2"]["gm_rms_ratio"] == pytest.approx(1.0)


@pytest.mark.parametrize("change, words", [
    (lambda rows, cost: rows[-1]["by_kind"]["u_turns"].update(rms_cte_L=0.9 * 0.4 * 1.11),
     "worst_category_ratio"),                     # one category 11 % worse than the best
    (lambda rows, cost: rows[-1].update(mean_abs_rudder_deg=5.01), "rudder_excess_deg"),
    (lambda rows, cost: cost["x_s2"].update(median_us=60.0), "cost_factor"),   # 83x only
    (lambda rows, cost: [r["by_kind"][k].update(rms_cte_L=0.6 * REF_RMS[k]) for r in rows
                         if r["controller"] == "nmpc" for k in KINDS], "gm_vs_nmpc"),
])
def test_one_failed_test_of_one_seed_in_one_condition_fails_the_moonshot(change, words):
    rows, cost = _suite()
    change(rows, cost)
    g = v2.verdicts(rows, cost, ["calm", "wind"])["moonshot"]["groups"]["x"]
    assert not g["moonshot"]
    wind = g["conditions"]["wind"]
    assert wind["seeds_passed"] == 2 or words == "gm_vs_nmpc"
    assert "x, wind: " in "\n".join(v2.verdict_lines(v2.verdicts(rows, cost, ["calm", "wind"])))


def test_no_moonshot_without_the_nmpc_or_a_required_condition_or_three_seeds():
    rows, cost = _suite()
    no_nmpc = [r for r in rows if r["controller"] != "nmpc"]
    v = v2.verdicts(no_nmpc, cost, ["calm", "wind"])
    assert not v["moonshot"]["moonshot"] and v["nmpc_target"] == {}
    assert v["moonshot"]["groups"]["x"]["conditions"]["calm"]["gm_vs_nmpc"] is None
    v = v2.verdicts(rows, cost, ["calm", "wind", "bft8"])
    assert v["moonshot"]["missing_conditions"] == ["bft8"] and not v["moonshot"]["moonshot"]
    assert "lacks the protocol's conditions bft8" in v2.verdict_lines(v)[0]
    two = [r for r in rows if r["controller"] != "x_s2"]
    assert not v2.verdicts(two, cost, ["calm", "wind"])["moonshot"]["moonshot"]
    no_reference = [r for r in rows if r["controller"] != "pd_tuned"]    # no ratios at all
    assert not v2.verdicts(no_reference, cost, ["calm", "wind"])["moonshot"]["moonshot"]


def test_nmpc_target_half_of_pd_tuned_on_sharp_corners_and_u_turns_at_no_more_rudder():
    rows, cost = _suite(("calm",))
    nmpc = next(r for r in rows if r["controller"] == "nmpc")
    assert not v2.verdicts(rows, cost, ["calm"])["nmpc_target"]["calm"]["met"]   # 0.7
    nmpc["by_kind"]["sharp_corners"]["rms_cte_L"] = 0.45          # 0.5 of 0.9
    nmpc["by_kind"]["u_turns"]["rms_cte_L"] = 0.2                 # 0.5 of 0.4
    t = v2.verdicts(rows, cost, ["calm"])["nmpc_target"]["calm"]
    assert t["met"] and t["rms_ratio"] == pytest.approx({"sharp_corners": 0.5, "u_turns": 0.5})
    nmpc["mean_abs_rudder_deg"] = 5.5
    assert not v2.verdicts(rows, cost, ["calm"])["nmpc_target"]["calm"]["met"]


def test_registry_order_evaluate_names_and_unknown_names(monkeypatch):
    import training.evaluate
    from kcs_guidance.controllers import PDILOSController
    from training.benchmark import build_entries
    got = build_entries(None, {}, False, ["pd_tuned", "pd", "pd"])
    assert [(e.label, e.kind) for e in got] == [("pd_tuned", "pd"), ("pd", "pd")]
    real = training.evaluate.make_factories
    monkeypatch.setattr(training.evaluate, "make_factories", lambda p, t, names, *a: {
        n: PDILOSController for n in names if n in ("pd_wheelover", "nmpc")} or real(p, t, names))
    got = build_entries(None, {}, False, ["nmpc", "pd_wheelover"])
    assert [(e.label, e.kind) for e in got] == [("nmpc", "classical"), ("pd_wheelover", "pd")]
    assert got[0].factory().name == "nmpc"
    with pytest.raises(ValueError, match="unknown 'nope'.*known: pd, pd_tuned"):
        build_entries(None, {}, False, ["nope"])


def test_conditions_by_name_and_the_headline_set(capsys):
    from training.benchmark import conditions_from, headline_condition_names, main
    names = [c["name"] for c in conditions_from(["headline"])]
    assert names == headline_condition_names()
    assert names[0] == "calm" and names[1].startswith("wind_") and names[2:] == [
        "bft6", "bft6_c10", "bft8", "bft8_c10", "calm_slow"]
    assert [c["name"] for c in conditions_from(["bft8", "calm", "bft8"])] == ["bft8", "calm"]
    with pytest.raises(ValueError, match=r"unknown \['bft13'\]"):
        conditions_from(["bft13"])
    assert main(["--conditions", "calm", "--sea-states", "bft4", "--no-discover"]) == 2
    assert "give one of them" in capsys.readouterr().err


def _git(root, *args):
    subprocess.run(["git", "-C", str(root), *args], check=True, capture_output=True)


def test_protocol_commit_names_the_commit_or_uncommitted(tmp_path):
    f = tmp_path / "docs" / "protocol.md"
    f.parent.mkdir()
    f.write_text("rules\n")
    _git(tmp_path, "init", "-q")
    assert v2.protocol_commit(f, tmp_path)["commit"] == "uncommitted"
    _git(tmp_path, "add", "docs/protocol.md")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "protocol")
    sha = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "HEAD"], check=True,
                         capture_output=True, text=True).stdout.strip()
    assert v2.protocol_commit(f, tmp_path) == {"file": "docs/protocol.md", "commit": sha}
    f.write_text("rules, moved\n")
    out = v2.protocol_commit(f, tmp_path)
    assert out["commit"] == "uncommitted" and "differs from HEAD" in out["warning"]


def test_a_small_run_has_both_protocols_and_the_costs():
    from training.benchmark import CONDITIONS, benchmark, build_entries, markdown
    from training.evaluation.heldout import heldout_suite
    suite = [(k, sc) for k, sc in heldout_suite() if sc.name in ("sharp_corners_0", "u_turns_0")]
    entries = build_entries(None, {}, False, ["pd", "pd_tuned"])
    result = benchmark(entries, suite, conditions=[CONDITIONS[0]()], cost_repeats=1)
    for r in result["rows"]:
        assert r["n_completed_v2"] >= r["n_completed"]        # v2 only widens the tolerances
        assert set(r["by_kind"]) == {"sharp_corners", "u_turns"}
    assert result["rows"][1]["v2"]["gm_rms_ratio"] == pytest.approx(1.0)
    assert set(result["decision_cost"]["controllers"]) == {"pd", "pd_tuned"}
    assert result["v2"]["moonshot"]["missing_conditions"] == result["v2"][
        "required_conditions"][1:]
    md = markdown(result)
    assert "### v2 headline, calm" in md and "## Protocol v1 tables" in md
    assert md.index("v2 headline") < md.index("Protocol v1") < md.index("Verdict:")
