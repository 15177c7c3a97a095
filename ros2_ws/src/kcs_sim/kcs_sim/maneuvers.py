"""IMO standard manoeuvres of the KCS model: 35 deg turning circles and 10/10, 20/20 zig-zags.

Definitions (IMO MSC.137(76) and its explanatory notes MSC/Circ.1053), all from a steady
approach at u' = 1 (the design speed, Fn 0.26) with the rudder at 0 and the command executed at
t = 0 through the rudder actuator (5 deg/s):

- advance: distance along the original heading when the heading has changed by 90 deg;
- transfer: distance normal to the original heading at 90 deg of heading change;
- tactical diameter: distance normal to the original heading at 180 deg of heading change;
- zig-zag a/b: rudder to a deg (starboard first), reversed to -a each time the heading change
  reaches +-b deg; the first (second) overshoot angle is the heading's excursion beyond b after
  the first (second) rudder reversal.

Criteria (MSC.137(76) 5.3-5.4): advance <= 4.5 L, tactical diameter <= 5 L; 10/10 first
overshoot <= 10 deg if L/V < 10 s, <= 20 deg if L/V >= 30 s, else 5 + 0.5 L/V; second
<= 25 deg / 40 deg / 17.5 + 0.75 L/V; 20/20 first overshoot <= 25 deg. KCS: L/V = 18.6 s.

Integration: :func:`kcs_sim.model.step_nd` with dt 0.1 nd (one RK4 step, the same sub-step as
the default 0.3 nd / 3 sub-steps; a coarser dt_nd uses sub-steps of at most 0.1). Heading
events are located inside a step with cubic Hermite interpolation (positions and heading have
their derivatives from the model), and the zig-zag rudder reversal is executed at the
interpolated crossing time.

Run: ``python -m kcs_sim.maneuvers [--json] [--plot DIR]`` (``ros2 run kcs_sim maneuvers``).
"""

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from kcs_common.results import command_line, publish
from kcs_sim.constants import TIME_SCALE_S
from kcs_sim.model import PSI, R, X, Y, derivative_nd, initial_state, step_nd

DT_ND = 0.1
SUBSTEP_ND = 0.1   # RK4 sub-step, as in the default step_nd(dt_nd=0.3, substeps=3)
SIDES = ("starboard", "port")
ZIGZAGS = ((10.0, 10.0), (20.0, 20.0))


@dataclass
class TurningResult:
    """35 deg (or other) turning circle; lengths in L, time in L / U_des."""

    side: str
    rudder_deg: float
    advance_L: float
    transfer_L: float
    tactical_diameter_L: float
    t_nd: np.ndarray = field(repr=False)
    states: np.ndarray = field(repr=False)      # (T, 7)
    point_90_L: Tuple[float, float] = (0.0, 0.0)
    point_180_L: Tuple[float, float] = (0.0, 0.0)


@dataclass
class ZigzagResult:
    """a/b zig-zag: overshoot angles [deg] and the time histories."""

    rudder_deg: float
    heading_deg: float
    overshoot_deg: List[float]
    t_nd: np.ndarray = field(repr=False)
    states: np.ndarray = field(repr=False)      # (T, 7)
    delta_c_rad: np.ndarray = field(repr=False)  # command in force after each sample
    peaks: List[Tuple[float, float]] = field(default_factory=list)  # (t_nd, psi_deg)


def imo_limits(l_over_v_s: float = TIME_SCALE_S) -> Dict[str, float]:
    """IMO MSC.137(76) limits for a ship with L/V = ``l_over_v_s`` [s]."""
    lv = l_over_v_s
    first = 10.0 if lv < 10.0 else 20.0 if lv >= 30.0 else 5.0 + 0.5 * lv
    second = 25.0 if lv < 10.0 else 40.0 if lv >= 30.0 else 17.5 + 0.75 * lv
    return {"advance_L": 4.5, "tactical_diameter_L": 5.0, "zz10_first_deg": first,
            "zz10_second_deg": second, "zz20_first_deg": 25.0}


def _step(state: np.ndarray, delta_c: float, dt_nd: float) -> np.ndarray:
    """step_nd over dt_nd with RK4 sub-steps of at most SUBSTEP_ND."""
    return step_nd(state, delta_c, dt_nd, substeps=max(1, math.ceil(dt_nd / SUBSTEP_ND - 1e-9)))


def _hermite(p0: float, p1: float, d0: float, d1: float, h: float, s: float) -> float:
    """Cubic Hermite value at fraction s of a step of length h (values p, slopes d)."""
    s2 = s * s
    s3 = s2 * s
    return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * d0
            + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * d1)


def _crossing(p0: float, p1: float, d0: float, d1: float, h: float, level: float) -> float:
    """Fraction s in [0, 1] where the Hermite curve through the step reaches ``level``."""
    lo, hi = 0.0, 1.0
    f_lo = p0 - level
    for _ in range(60):  # bisection: p crosses level once inside the step
        mid = 0.5 * (lo + hi)
        f_mid = _hermite(p0, p1, d0, d1, h, mid) - level
        if (f_mid > 0.0) == (f_lo > 0.0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def turning_circle(side: str = "starboard", rudder_deg: float = 35.0, u0_nd: float = 1.0,
                   dt_nd: float = DT_ND, heading_change_end_deg: float = 400.0) -> TurningResult:
    """Turning circle to ``side`` with ``rudder_deg``; runs until the heading has changed by
    ``heading_change_end_deg`` (>= 180) and returns advance, transfer, tactical diameter [L]."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    if not 0.0 < rudder_deg <= 35.0:
        raise ValueError(f"rudder_deg must be in (0, 35], got {rudder_deg!r}")
    if not heading_change_end_deg >= 180.0:
        raise ValueError("heading_change_end_deg must be >= 180")
    sign = 1.0 if side == "starboard" else -1.0
    delta_c = sign * math.radians(rudder_deg)
    s = initial_state(u_nd=u0_nd)
    d = derivative_nd(s, delta_c)
    ts, states = [0.0], [s]
    events: Dict[float, Tuple[float, float]] = {}
    t = 0.0
    end = math.radians(heading_change_end_deg)
    max_steps = int(400.0 / dt_nd)
    for _ in range(max_steps):
        s1 = _step(s, delta_c, dt_nd)
        d1 = derivative_nd(s1, delta_c)
        for target_deg in (90.0, 180.0):
            level = math.radians(target_deg)
            if target_deg not in events and sign * s[PSI] < level <= sign * s1[PSI]:
                frac = _crossing(sign * s[PSI], sign * s1[PSI], sign * d[PSI], sign * d1[PSI],
                                 dt_nd, level)
                events[target_deg] = (_hermite(s[X], s1[X], d[X], d1[X], dt_nd, frac),
                                      _hermite(s[Y], s1[Y], d[Y], d1[Y], dt_nd, frac))
        t += dt_nd
        s, d = s1, d1
        ts.append(t)
        states.append(s)
        if sign * s[PSI] >= end:
            break
    else:
        raise RuntimeError(f"turning circle ({side}) did not reach {heading_change_end_deg} deg")
    x90, y90 = events[90.0]
    x180, y180 = events[180.0]
    return TurningResult(side=side, rudder_deg=rudder_deg, advance_L=x90, transfer_L=sign * y90,
                         tactical_diameter_L=sign * y180, t_nd=np.array(ts),
                         states=np.array(states), point_90_L=(x90, y90),
                         point_180_L=(x180, y180))


def _check_zigzag(rudder_deg: float, heading_deg: float, reversals: int) -> None:
    """ValueError naming the first zig-zag argument out of range."""
    if not 0.0 < rudder_deg <= 35.0:
        raise ValueError(f"rudder_deg must be in (0, 35], got {rudder_deg!r}")
    if not heading_deg > 0.0:
        raise ValueError(f"heading_deg must be > 0, got {heading_deg!r}")
    if reversals < 2:
        raise ValueError("reversals must be >= 2")


def zigzag(rudder_deg: float = 10.0, heading_deg: Optional[float] = None, u0_nd: float = 1.0,
           dt_nd: float = DT_ND, reversals: int = 4) -> ZigzagResult:
    """Zig-zag ``rudder_deg``/``heading_deg`` (starboard first) with ``reversals`` >= 2 rudder
    reversals; returns the overshoot angle after each reversal [deg] (first, second, ...)."""
    heading_deg = rudder_deg if heading_deg is None else heading_deg
    _check_zigzag(rudder_deg, heading_deg, reversals)
    delta_c = math.radians(rudder_deg)
    switch = math.radians(heading_deg)
    s = initial_state(u_nd=u0_nd)
    d = derivative_nd(s, delta_c)
    t = 0.0
    ts, states, cmds = [0.0], [s], [delta_c]
    overshoots: List[float] = []
    peaks: List[Tuple[float, float]] = []
    n_rev = 0
    watching_peak = False
    max_steps = int(400.0 / dt_nd)
    for _ in range(max_steps):
        s1 = _step(s, delta_c, dt_nd)
        d1 = derivative_nd(s1, delta_c)
        sign = 1.0 if delta_c > 0.0 else -1.0  # the rudder pushes the heading this way
        if n_rev < reversals and sign * s[PSI] < switch <= sign * s1[PSI]:
            # reverse the rudder at the interpolated crossing: redo the step up to it
            frac = _crossing(sign * s[PSI], sign * s1[PSI], sign * d[PSI], sign * d1[PSI],
                             dt_nd, switch)
            h = max(frac * dt_nd, 1e-9)
            s1 = _step(s, delta_c, h)
            t += h
            delta_c = -delta_c
            n_rev += 1
            watching_peak = True
            d1 = derivative_nd(s1, delta_c)
        else:
            t += dt_nd
            if watching_peak and s[R] * s1[R] <= 0.0 and s[R] != 0.0:
                # yaw rate through zero: heading extremum, Hermite in r for time and psi
                h = dt_nd
                frac = _crossing(s[R], s1[R], d[R], d1[R], h, 0.0)
                psi_peak = _hermite(s[PSI], s1[PSI], d[PSI], d1[PSI], h, frac)
                peaks.append((t - h + frac * h, math.degrees(psi_peak)))
                overshoots.append(abs(math.degrees(psi_peak)) - heading_deg)
                watching_peak = False
                if len(overshoots) == reversals:
                    ts.append(t)
                    states.append(s1)
                    cmds.append(delta_c)
                    break
        s, d = s1, d1
        ts.append(t)
        states.append(s)
        cmds.append(delta_c)
    else:
        raise RuntimeError(f"zig-zag {rudder_deg}/{heading_deg} did not finish")
    return ZigzagResult(rudder_deg=rudder_deg, heading_deg=heading_deg,
                        overshoot_deg=overshoots, t_nd=np.array(ts), states=np.array(states),
                        delta_c_rad=np.array(cmds), peaks=peaks)


def run_all() -> Tuple[Dict, Dict[str, TurningResult], Dict[str, ZigzagResult]]:
    """All standard manoeuvres: (JSON-ready summary, turning results, zig-zag results)."""
    turns = {side: turning_circle(side) for side in SIDES}
    zigs = {f"{a:g}/{b:g}": zigzag(a, b) for a, b in ZIGZAGS}
    summary = {
        "turning": {side: {"advance_L": r.advance_L, "transfer_L": r.transfer_L,
                           "tactical_diameter_L": r.tactical_diameter_L}
                    for side, r in turns.items()},
        "zigzag": {name: {"overshoot_deg": z.overshoot_deg[:2]} for name, z in zigs.items()},
    }
    return summary, turns, zigs


def criteria(summary: Dict, l_over_v_s: float = TIME_SCALE_S) -> List[Tuple[str, float, float,
                                                                              bool]]:
    """(criterion, value, limit, passed) for every IMO MSC.137(76) check of ``summary``."""
    lim = imo_limits(l_over_v_s)
    rows = []
    for side in SIDES:
        tc = summary["turning"][side]
        rows.append((f"advance, {side} [L]", tc["advance_L"], lim["advance_L"]))
        rows.append((f"tactical diameter, {side} [L]", tc["tactical_diameter_L"],
                     lim["tactical_diameter_L"]))
    z10 = summary["zigzag"]["10/10"]["overshoot_deg"]
    z20 = summary["zigzag"]["20/20"]["overshoot_deg"]
    rows.append(("10/10 first overshoot [deg]", z10[0], lim["zz10_first_deg"]))
    rows.append(("10/10 second overshoot [deg]", z10[1], lim["zz10_second_deg"]))
    rows.append(("20/20 first overshoot [deg]", z20[0], lim["zz20_first_deg"]))
    return [(name, value, limit, value <= limit) for name, value, limit in rows]


def _table(summary: Dict) -> str:
    tc = summary["turning"]
    zz = summary["zigzag"]
    lines = [
        "KCS 3-DOF MMG: IMO standard manoeuvres from u' = 1 (Fn 0.26, L/V = "
        f"{TIME_SCALE_S:.1f} s)",
        "",
        f"{'35 deg turning circle':<26}{'starboard':>11}{'port':>9}",
    ]
    for key, label in (("advance_L", "advance [L]"), ("transfer_L", "transfer [L]"),
                       ("tactical_diameter_L", "tactical diameter [L]")):
        lines.append(f"  {label:<24}{tc['starboard'][key]:>11.3f}{tc['port'][key]:>9.3f}")
    lines += ["", f"{'zig-zag':<26}{'1st [deg]':>11}{'2nd [deg]':>11}"]
    for name, z in zz.items():
        first, second = z["overshoot_deg"]
        lines.append(f"  {name + ' overshoot':<24}{first:>11.2f}{second:>11.2f}")
    lines += ["", "IMO MSC.137(76) criteria"]
    for name, value, limit, ok in criteria(summary):
        lines.append(f"  {name:<32}{value:>8.2f} <= {limit:<6.2f} {'PASS' if ok else 'FAIL'}")
    return "\n".join(lines)


def plot(turns: Dict[str, TurningResult], zigs: Dict[str, ZigzagResult],
         out_dir: str) -> List[str]:
    """Write the manoeuvring-report figures (PNG) to ``out_dir``; returns the file paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    lim = imo_limits()
    paths = []

    fig, ax = plt.subplots(figsize=(7.5, 7.0))
    colours = {"starboard": "tab:green", "port": "tab:red"}
    for side, r in turns.items():
        ax.plot(r.states[:, Y], r.states[:, X], color=colours[side],
                label=f"{side}: advance {r.advance_L:.2f} L, tactical diameter "
                      f"{r.tactical_diameter_L:.2f} L")
        ax.plot(*r.point_90_L[::-1], "o", color=colours[side])
        ax.plot(*r.point_180_L[::-1], "s", color=colours[side])
    ax.axhline(lim["advance_L"], color="k", ls="--", lw=0.8,
               label=f"IMO limit: advance {lim['advance_L']} L")
    for sgn in (-1.0, 1.0):
        ax.axvline(sgn * lim["tactical_diameter_L"], color="k", ls=":", lw=0.8,
                   label=f"IMO limit: tactical diameter {lim['tactical_diameter_L']} L"
                   if sgn > 0 else None)
    ax.plot([], [], "ko", label="90 deg heading change")
    ax.plot([], [], "ks", label="180 deg heading change")
    ax.set_xlabel("y, east (transfer) [L]")
    ax.set_ylabel("x, north (advance) [L]")
    ax.set_title("KCS 35 deg turning circles from u' = 1 (Fn 0.26)")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
    path = os.path.join(out_dir, "turning_circle.png")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    paths.append(path)

    for name, z in zigs.items():
        paths.append(_plot_zigzag(plt, name, z, lim, out_dir))
    return paths


def _plot_zigzag(plt, name: str, z: ZigzagResult, lim: Dict[str, float], out_dir: str) -> str:
    """One zig-zag figure; each overshoot and IMO limit is labelled where its value is: as a
    bracket from the +-b heading line to the peak (to the limit line), not beside the line."""
    fig, ax = plt.subplots(figsize=(8.5, 4.8))
    t_s = z.t_nd * TIME_SCALE_S
    b = z.heading_deg
    ax.plot(t_s, np.degrees(z.states[:, PSI]), color="tab:blue", label="heading change")
    ax.plot(t_s, np.degrees(z.states[:, 6]), color="tab:orange", label="rudder angle")
    ax.step(t_s, np.degrees(z.delta_c_rad), where="post", color="tab:orange", ls=":",
            lw=0.8, label="rudder command")
    for sgn in (-1.0, 1.0):
        ax.axhline(sgn * b, color="k", lw=0.6, ls="--")
    limits = [(1.0, lim["zz10_first_deg"] if z.rudder_deg == 10.0 else lim["zz20_first_deg"],
               "1st", "tab:red")]
    if z.rudder_deg == 10.0:
        limits.append((-1.0, lim["zz10_second_deg"], "2nd", "tab:purple"))
    t_end = t_s[-1]
    for sgn, limit, nth, colour in limits:
        level = sgn * (b + limit)
        ax.axhline(level, color=colour, lw=0.8, ls="-.",
                   label=f"IMO limit, {nth} overshoot: {b:g} + {limit:.1f} = {b + limit:.1f} deg")
        ax.annotate("", xy=(t_end, level), xytext=(t_end, sgn * b),
                    arrowprops=dict(arrowstyle="<->", color=colour, lw=0.8))
        ax.annotate(f"limit {limit:.1f} deg", (t_end, sgn * (b + limit / 2)), color=colour,
                    textcoords="offset points", xytext=(-4, 0), ha="right", va="center",
                    fontsize=8)
    for k, (tp, psi_deg) in enumerate(z.peaks[:2]):
        sgn = 1.0 if psi_deg > 0 else -1.0
        t_peak = tp * TIME_SCALE_S
        ax.plot(t_peak, psi_deg, "kv" if sgn > 0 else "k^")
        ax.annotate("", xy=(t_peak, psi_deg), xytext=(t_peak, sgn * b),
                    arrowprops=dict(arrowstyle="<->", color="k", lw=0.8, shrinkA=0, shrinkB=0))
        ax.annotate(f"{('1st', '2nd')[k]} overshoot {z.overshoot_deg[k]:.2f} deg",
                    (t_peak, sgn * b + (psi_deg - sgn * b) / 2), textcoords="offset points",
                    xytext=(6, 0), va="center", fontsize=8)
    ax.margins(y=0.12)
    ax.set_xlabel("time [s] (full scale)")
    ax.set_ylabel("angle [deg]")
    ax.set_title(f"KCS {name} zig-zag from u' = 1 (Fn 0.26); overshoot = heading beyond "
                 f"+-{b:g} deg")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2)
    path = os.path.join(out_dir, f"zigzag_{name.replace('/', '_')}.png")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv: Optional[List[str]] = None) -> int:
    """CLI: table with IMO pass/fail (or --json); --plot DIR writes PNGs. Exit code 0 when
    every IMO criterion passes, 1 otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--plot", metavar="DIR", help="write the report figures (PNG) to DIR")
    parser.add_argument("--wind-keeping", action="store_true",
                        help="also the wind-keeping report (kcs_sim.wind_keeping): steady "
                             "rudder and drift in a beam wind and a current (JSON key "
                             "'wind_keeping'; without the flag the output is as before)")
    args = parser.parse_args(argv)
    summary, turns, zigs = run_all()
    keeping = None
    if args.wind_keeping:
        from kcs_sim.wind_keeping import report, table
        keeping = {m: report(m) for m in ("blendermann", "paper")}
        if args.json:
            summary = dict(summary, wind_keeping=keeping)
    print(json.dumps(summary) if args.json else _table(summary))
    if keeping is not None and not args.json:
        print("\n" + "\n\n".join(table(rows) for rows in keeping.values()))
    if args.plot:
        for path in plot(turns, zigs, args.plot):
            print(f"wrote {path}", file=sys.stderr if args.json else sys.stdout)
    checks = [dict(criterion=name, value=value, limit=limit, passed=ok)
              for name, value, limit, ok in criteria(summary)]
    publish("maneuvers", dict(summary, imo_criteria=checks),
            command_line("kcs_sim.maneuvers", argv))
    return 0 if all(c["passed"] for c in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
