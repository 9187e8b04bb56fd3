"""The one-screen text summary of a run (what `wbc run` prints), from its ``summary.json``."""

from __future__ import annotations

from typing import Any

__all__ = ["format_summary"]


def format_summary(summary: dict, out) -> str:
    """A one-screen summary of a run."""
    def mm(key: str) -> str:
        v = summary.get(key)
        return "n/a" if v is None else f"{1000 * v:.2f} mm"

    if summary["fell"]:
        outcome = f"FELL at {summary['fall_time_s']:.2f} s"
    elif summary.get("safe_state"):
        outcome = f"STOPPED by the safety supervisor at {summary['safe_state']['time_s']:.2f} s"
    else:
        outcome = "stayed up"
    lines = [
        f"scenario {summary['scenario']} ({summary['duration_s']:.2f} s simulated, ZMP regulation "
        f"{summary['zmp_mode']}): {outcome}",
        f"  CoM error RMS {mm('com_err_rms_m')}, max {mm('com_err_max_m')}; feet error max "
        f"{mm('feet_pos_err_max_m')} / {summary['feet_ori_err_max_rad']:.4f} rad",
        f"  ZMP error RMS {mm('zmp_err_rms_m')}, max {mm('zmp_err_max_m')}",
    ]
    if summary.get("plant"):
        lines.append(f"  plant: {summary['plant']['description']}")
    if "push_force_n" in summary:
        rec = summary["zmp_recovery_time_s"]
        lines.append(
            f"  push {summary['push_impulse_ns']:.2f} N s at {summary['push_direction_deg']:g} deg: "
            f"ZMP recovery {'n/a' if rec is None else f'{rec:.3f} s'}"
        )
    if summary.get("oscillating"):
        std = summary["zmp_std_last_s_m"]
        worst = max((v for side in std.values() for v in side if v == v), default=float("nan"))
        lines.append(f"  OSCILLATING over the last second (a limit cycle): ZMP std up to "
                     f"{1000 * worst:.1f} mm, load difference {summary['load_diff_ptp_last_s_n']:.1f} N "
                     "peak to peak; counted as not survived")
    missed = [k for k, v in (summary.get("targets") or {}).items() if not v["met"]]
    if missed:
        lines.append("  targets missed: " + ", ".join(
            f"{k} {v['value']:.4g} {'<' if v['value'] < v['target'] else '>'} {v['target']:g}"
            for k, v in ((k, summary["targets"][k]) for k in missed)))
    lifted = {s: v for s, v in (summary.get("lift_off") or {}).items() if v["total_s"] > 0}
    if lifted:
        lines.append("  foot lift-off in double support: " + ", ".join(
            f"{s} {v['total_s']:.3f} s (longest {v['longest_s']:.3f} s)" for s, v in lifted.items()))
    if summary.get("hand_err_final_m") is not None:
        lines.append(_hands_line(summary))
    if summary.get("com_depth_asked_m") is not None:
        asked, reached = summary["com_depth_asked_m"], summary["com_depth_reached_m"]
        short = asked - reached > 0.005
        at = summary.get("joints_at_limit") or {}
        lines.append(
            f"  squat depth {1000 * reached:.1f} mm of {1000 * asked:.1f} mm asked"
            + (" (out of reach: followed as far as it goes)" if short else "")
            + (f"; at their limits: {', '.join(f'{j} ({s})' for j, s in at.items())}"
               if at else ""))
    if summary.get("periodicity_rad") is not None:
        lines.append(f"  periodicity (max |q(t) - q(t-T)| over the last cycle): "
                     f"{summary['periodicity_rad']:.2e} rad")
    lines.append(
        f"  tick {summary['tick_us_median']:.0f} us median, {summary['tick_us_p99']:.0f} us p99; "
        f"{summary['real_time_factor']:.1f}x real time; {summary['nan_commands']} NaN commands, "
        f"{summary['limit_violations']} limit violations"
    )
    if summary.get("warmup_s", 0.0) > 1.0:
        lines.append(f"  the first ticks took {summary['warmup_s']:.1f} s: numba compiled the "
                     "kernels (cached for the next runs; not in the real-time factor)")
    faults = summary.get("faults") or []
    if faults:
        lines.append(f"  {len(faults)} fault(s) detected:")
        for f in faults[:8]:
            cleared = "" if f.get("cleared_s") is None else f", cleared at {f['cleared_s']:.3f} s"
            lines.append(f"    {f['time_s']:.3f} s {f['kind']} ({f['source']}): {f['detail']} -> "
                         f"{f['fallback']}{cleared}")
        if len(faults) > 8:
            lines.append(f"    ... {len(faults) - 8} more in summary.json")
    elif "faults" in summary:
        lines.append("  no fault detected")
    if summary.get("safe_state"):
        st = summary["safe_state"]
        lines.append(f"  SAFE STATE at {st['time_s']:.3f} s: {st['reason']}; {st['action']}")
    if "watchdog_overruns" in summary:
        lines.append(f"  watchdog: {summary['watchdog_overruns']} tick(s) over the "
                     f"{summary['watchdog']['budget_us']:.0f} us budget")
    lines.append(f"  wrote {out}/log.csv, summary.json, zmp.png, joints.png, com.png")
    return "\n".join(lines)


def _hands_line(s: dict[str, Any]) -> str:
    """The manipulation scenarios' line: hand errors, the CoM's ground projection, the ZMP's
    margin, and the carry's or the push's own measure."""
    def mm(key: str) -> str:
        v = s.get(key)
        return "n/a" if v is None else f"{1000 * v:.1f} mm"

    line = (f"  hand error final {mm('hand_err_final_m')}, max after the approach "
            f"{mm('hand_err_max_m')}; CoM x,y error max {mm('com_xy_err_max_m')}; ZMP margin "
            f"min {mm('zmp_margin_min_m')}")
    if "zmp_back_s" in s:
        back = s["zmp_back_s"]
        line += ("; feet ZMP back within 5 mm " + ("never" if back is None else f"in {back:.2f} s")
                 + f" (shift max {mm('zmp_shift_max_m')})")
    if "zmp_offset_held_m" in s:
        line += f"; ZMP offset under the held force {mm('zmp_offset_held_m')}"
    return line
