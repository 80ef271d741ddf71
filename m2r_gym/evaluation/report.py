"""Reporting: the tables (CSV, markdown) and figures of an evaluation, from its episodes and statistics."""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from m2r_gym.evaluation.episodes import TrackEpisode
from m2r_gym.evaluation.statistics import Estimate

COLUMNS = ("method", "env", "n_episodes", "rms_error_mean", "rms_error_ci95", "max_error_mean", "rms_torque_mean",
           "success_rate", "iqm", "ci_low", "ci_high")  # fmt: skip
#: the columns of evaluations with reconfiguration events
EVENT_COLUMNS = ("events", "events_skipped", "post_event_rms_mean", "unstable_episodes")
REACH_COLUMNS = ("method", "env", "n_episodes", "final_distance_mean", "final_distance_ci95", "ci_low", "ci_high",
                 "iqm", "mean_distance_mean", "tracking_rms_mean", "rms_torque_mean", "unstable_episodes",
                 "success_rate")  # fmt: skip
LOCOMOTION_COLUMNS = ("method", "env", "n_episodes", "forward_speed_mean", "forward_speed_ci95", "ci_low", "ci_high",
                      "iqm", "distance_mean", "flip_rate", "unstable_rate", "cost_of_transport_mean",
                      "success_rate")  # fmt: skip
GAIN_COLUMNS = ("method", "reference", "gain_mean", "ci_low", "ci_high")
ANALYTIC_COLOR, LEARNED_COLORS = "#999999", {"pure_rl": "#000000", "residual_rl": "#2ca02c"}
PROFILE_COLORS = {"pd": "C0", "computed_torque": "C1", "adaptive_model_free": "C4", "adaptive": "C3"}
BOOTSTRAP_NOTE = ("{n} held-out assemblies × {episodes} episodes; CIs: stratified bootstrap over assemblies (strata: "
                  "module counts; episodes averaged per assembly first).")  # fmt: skip


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]], align: str | None = None) -> str:
    """A markdown table; ``align`` has one letter per column (``l`` or ``r``; default: first left, rest right)."""
    align = align or "l" + "r" * (len(header) - 1)
    rule = ["---" if a == "l" else "---:" for a in align]
    lines = ["| " + " | ".join(map(str, r)) + " |" for r in (header, rule, *rows)]
    return "\n".join(lines) + "\n"


def write_csv(path: Path, rows: list[dict], columns: Sequence[str]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def _mean(values) -> float:
    values = list(values)
    return float(np.mean(values)) if values else float("nan")


def _track_columns(eps: list, success: float) -> dict:
    """Track-v0's columns besides the score: the largest error, the torque, and the events with the error after them."""
    return {"max_error_mean": _mean(ep.max_error for ep in eps), "rms_torque_mean": _mean(ep.rms_torque for ep in eps),
            "events": sum(ep.events for ep in eps), "events_skipped": sum(ep.events_skipped for ep in eps),
            "post_event_rms_mean": _mean(ep.post_event_rms for ep in eps if ep.events),  # NaN without events
            "unstable_episodes": sum(ep.unstable for ep in eps)}  # fmt: skip


def _reach_columns(eps: list, success: float) -> dict:
    return {"mean_distance_mean": _mean(ep.mean_distance for ep in eps),
            "tracking_rms_mean": _mean(ep.rms_error for ep in eps),
            "rms_torque_mean": _mean(ep.rms_torque for ep in eps),
            "unstable_episodes": sum(ep.unstable for ep in eps)}  # fmt: skip


def _locomotion_columns(eps: list, success: float) -> dict:
    """Locomotion-v0's columns besides the score; the cost of transport over the successful episodes (it is
    infinite without progress)."""
    return {"distance_mean": _mean(ep.distance for ep in eps), "flip_rate": _mean(ep.flipped for ep in eps),
            "unstable_rate": _mean(ep.unstable for ep in eps),
            "cost_of_transport_mean": _mean(ep.cost_of_transport for ep in eps if ep.success(success))}  # fmt: skip


def _err(x: float) -> str:
    """An RMS error [rad] with 3 significant digits: errors span micro- to deci-radians."""
    return f"{x:.3g}"


def _speed(x: float) -> str:
    return f"{x:.4f}"


def _track_table(rows: list[dict], success: float, events: bool) -> tuple[list[str], list[list]]:
    header = ["method", "episodes", "RMS error [rad], mean (95 % CI)", "IQM", "max error [rad]", "RMS torque [N·m]",
              f"success (stable, RMS error < {success * 1000:g} mrad)"]  # fmt: skip
    table = [[r["method"], r["n_episodes"], f"{_err(r['rms_error_mean'])} ({_err(r['ci_low'])} … {_err(r['ci_high'])})",
              _err(r["iqm"]), _err(r["max_error_mean"]), f"{r['rms_torque_mean']:.3f}", f"{r['success_rate']:.2f}"]
             for r in rows]  # fmt: skip
    if events:
        header += ["events", "skipped (no clear connector)", "RMS error 1 s after an event [rad]", "unstable episodes"]
        for line, r in zip(table, rows, strict=True):
            line += [r["events"], r["events_skipped"], _err(r["post_event_rms_mean"]), r["unstable_episodes"]]
    return header, table


def _reach_table(rows: list[dict], success: float, events: bool) -> tuple[list[str], list[list]]:
    header = ["method", "episodes", "final distance [m], mean (95 % CI)", "IQM", "mean distance [m]",
              "RMS torque [N·m]", "unstable", f"success (stable, closer than {success * 1000:g} mm)"]  # fmt: skip
    table = [[r["method"], r["n_episodes"], f"{_err(r['final_distance_mean'])} ({_err(r['ci_low'])} … "
              f"{_err(r['ci_high'])})", _err(r["iqm"]), _err(r["mean_distance_mean"]), f"{r['rms_torque_mean']:.3f}",
              r["unstable_episodes"], f"{r['success_rate']:.2f}"] for r in rows]  # fmt: skip
    return header, table


def _locomotion_table(rows: list[dict], success: float, events: bool) -> tuple[list[str], list[list]]:
    header = ["method", "episodes", "forward speed [m/s], mean (95 % CI)", "IQM", "distance [m]", "flips",
              "cost of transport", f"success (faster than {success:g} m/s)"]  # fmt: skip
    table = [[r["method"], r["n_episodes"], f"{r['forward_speed_mean']:.4f} ({r['ci_low']:.4f} … {r['ci_high']:.4f})",
              f"{r['iqm']:.4f}", f"{r['distance_mean']:.3f}", f"{r['flip_rate']:.2f}",
              f"{r['cost_of_transport_mean']:.3g}", f"{r['success_rate']:.2f}"] for r in rows]  # fmt: skip
    return header, table


@dataclass(frozen=True)
class Report:
    """How a task's results are written: the score's name, the CSV columns, the markdown table and its notes,
    the gains' wording, the figure's axis."""

    metric: str  #: the score every method is ranked by, an episode record's field
    higher_is_better: bool
    columns: tuple[str, ...]  #: ``results.csv``
    columns_of: Callable[[list, float], dict]  #: ``(episodes, success threshold)`` → the row's other columns
    table: Callable[[list[dict], float, bool], tuple[list[str], list[list]]]  #: ``(rows, success, events)``
    note: str  #: what the score and success are, after the table (``{success:g}``, ``{mrad:g}``, ``{mm:g}``)
    label: str  #: the score with its unit
    fmt: Callable[[float], str]  #: a score as text
    gains_intro: str
    per_episode: tuple[str, ...] = ()  #: the episode records' fields ``episodes.json`` keeps besides the score

    def gain_sentence(self, g: dict) -> str:
        """One line per gain: a speed ratio for a higher-is-better score, else the error's gain."""
        return _ratio_sentence(g) if self.higher_is_better else _gain_sentence(g)


GAINS_INTRO = ("Gain = 1 − mean RMS error / the reference's (> 0: lower error than the reference; paired bootstrap "
               "over the same assemblies):")  # fmt: skip
TRACK_REPORT = Report("rms_error", False, COLUMNS, _track_columns, _track_table,
                      "Success: stable, RMS error below {mrad:g} mrad.", "RMS tracking error [rad]", _err,
                      GAINS_INTRO, ("events", "post_event_rms", "unstable"))  # fmt: skip
REACH_REPORT = Report("final_distance", False, REACH_COLUMNS, _reach_columns, _reach_table,
                      "Score: the tip–target distance at the end. Success: stable, closer than {mm:g} mm.",
                      "final tip–target distance [m]", _err,
                      "Gain = 1 − mean final distance / the reference's (> 0: closer than the reference; paired "
                      "bootstrap over the same assemblies):", ("unstable",))  # fmt: skip
LOCOMOTION_REPORT = Report("forward_speed", True, LOCOMOTION_COLUMNS, _locomotion_columns, _locomotion_table,
                           "Forward speed: horizontal CoM displacement from the start ÷ episode time, 0 for a flipped "
                           "or blown-up episode. Success: faster than {success:g} m/s. Cost of transport: motor "
                           "energy / (m g distance), over the successful episodes.", "forward speed [m/s]", _speed,
                           "Speed ratios (mean forward speed ÷ the reference's; paired bootstrap over the same "
                           "assemblies):", ("flipped",))  # fmt: skip


def result_rows(report: Report, episodes: dict[str, list[list]], summary: dict[str, dict[str, Estimate]], env: str,
                success: float) -> list[dict]:  # fmt: skip
    """One ``results.csv`` row per method: the score's bootstrap mean (its CI and the CI's half width), IQM,
    success rate, and the task's other columns."""
    rows, m = [], report.metric
    for method, per_assembly in episodes.items():
        eps = [ep for row in per_assembly for ep in row]
        mean, iqm = summary[method]["mean"], summary[method]["iqm"]
        rows.append({**report.columns_of(eps, success), "method": method, "env": env, "n_episodes": len(eps),
                     f"{m}_mean": mean.value, f"{m}_ci95": (mean.ci_high - mean.ci_low) / 2, "ci_low": mean.ci_low,
                     "ci_high": mean.ci_high, "iqm": iqm.value,
                     "success_rate": float(np.mean([ep.success(success) for ep in eps]))})  # fmt: skip
    return rows


def gain_text(gain: float, ci_low: float, ci_high: float) -> tuple[str, str]:
    """A gain and its CI as text: ``"+12.3 %"``, or past doubling the error ratio (``"3.7e+04× the error"``,
    which reads better than a gain of −3 670 000 %)."""
    if gain <= -1:
        return f"{1 - gain:.3g}× the error", f"{1 - ci_high:.3g}× … {1 - ci_low:.3g}×"
    return f"{100 * gain:+.1f} %", f"{100 * ci_low:+.1f} … {100 * ci_high:+.1f} %"


def _gain_sentence(g: dict) -> str:
    """One line per gain, with its CI and whether the CI excludes 0; a method worse than its reference is
    said to be (``"12.0 % more error than pd, worse"``), not given a negative gain alone."""
    gain, ci = gain_text(g["gain_mean"], g["ci_low"], g["ci_high"])
    shown = g["ci_high"] < 0 or g["ci_low"] > 0
    verdict = "" if shown else " (the CI includes 0: no difference shown)"
    head = f"{g['method']} vs {g['reference']}: "
    if g["gain_mean"] <= -1:  # an error ratio speaks for itself
        return f"{head}{gain} (95 % CI {ci}){verdict}"
    if g["gain_mean"] < 0:
        worse = f"{-100 * g['gain_mean']:.1f} % more error than {g['reference']}, worse"
        return f"{head}{worse} (gain {gain}, 95 % CI {ci}){verdict}"
    return f"{head}gain {gain} (95 % CI {ci}){verdict}"


def _ratio_sentence(g: dict) -> str:
    """One line per speed ratio (``gains(..., higher_is_better=True)`` rows: ratio = 1 + gain), with its CI."""
    lo, hi = 1 + g["ci_low"], 1 + g["ci_high"]
    verdict = "" if lo > 1 or hi < 1 else " (the CI includes 1: no difference shown)"
    ratio = 1 + g["gain_mean"]
    return f"{g['method']} vs {g['reference']}: {ratio:.2f}× the speed (95 % CI {lo:.2f}× … {hi:.2f}×){verdict}"


def headroom_lines(gain_rows: list[dict], oracles: Sequence[str], base: str, what: str = "") -> list[str]:
    """Each oracle's headroom (its gain over ``base``) and each other method's fraction of it: the method's gain
    over ``base`` divided by the oracle's (point values of the two bootstrap means). Where the oracle's CI
    includes 0 (or it is worse) there is no headroom shown, and no fraction is given. ``what`` names the error
    (e.g. ``" in the 1 s after each event"``)."""
    over = {g["method"]: g for g in gain_rows if g["reference"] == base}
    lines = []
    for o in (o for o in oracles if o in over):
        head = over[o]
        ci = f"95 % CI {100 * head['ci_low']:+.2f} … {100 * head['ci_high']:+.2f} %"
        if head["ci_low"] <= 0:
            lines.append(f"{o}: no headroom shown over {base}{what} (gain {100 * head['gain_mean']:+.2f} %, {ci}): "
                         "no fraction is defined")  # fmt: skip
            continue
        lines.append(f"{o}: headroom {100 * head['gain_mean']:+.2f} % over {base}{what} ({ci})")
        for m, g in over.items():
            if m not in oracles:
                lines.append(f"{m}: {100 * g['gain_mean'] / head['gain_mean']:.0f} % of {o}'s headroom{what} "
                             f"({100 * g['gain_mean']:+.2f} % of {100 * head['gain_mean']:+.2f} %)")  # fmt: skip
    return lines


def results_markdown(
    report: Report,
    rows: list[dict],
    gain_rows: list[dict],
    strata: dict[str, dict[int, Estimate]],
    n_assemblies: int,
    episodes: int,
    success: float,
    best_analytic: str | None = None,
    events: bool = False,
    headroom: Sequence[str] = (),
    post_event_gains: Sequence[dict] = (),
) -> str:
    """``results.md``: methods with bootstrap CIs, the gains with theirs, and the table by module count;
    with ``events`` (a reconfiguration evaluation) the events, the error after them and the unstable count;
    ``headroom``: the lines of :func:`headroom_lines`; ``post_event_gains``: gains on the error in the 1 s after
    each event."""
    header, table = report.table(rows, success, events)
    note = report.note.format(success=success, mrad=success * 1000, mm=success * 1000)
    best = f" Best tuned analytic controller (chosen on the tuning set): {best_analytic}." if best_analytic else ""
    out = [markdown_table(header, table), "",
           f"{BOOTSTRAP_NOTE.format(n=n_assemblies, episodes=episodes)} {note}{best}", ""]  # fmt: skip
    sections = [
        (report.gains_intro, gain_rows),
        ("The same gains on the RMS error in the 1 s after each event:", post_event_gains),
    ]
    for intro, gains in sections:
        if gains:
            out += [intro, "", *[f"- {report.gain_sentence(g)}" for g in gains], ""]
    if headroom:
        out += ["Headroom: an oracle's gain over the deployable controller it bounds, and each method's fraction of "
                "it (bounds, not deployable methods; docs/results.md, \"Headroom\"):", ""]  # fmt: skip
        out += [f"- {line}" for line in headroom]
        out.append("")
    label = report.label.replace("RMS tracking error", "RMS error")
    out += [f"Mean {label} by module count (95 % CI):", "", _strata_table(strata, report.fmt)]
    return "\n".join(out)


def _strata_table(strata: dict[str, dict[int, Estimate]], fmt) -> str:
    """Methods × module counts: each stratum's estimate with its CI, numbers written by ``fmt``."""
    counts = sorted(next(iter(strata.values())))
    header = ["method", *[f"{n} modules" for n in counts]]
    table = [[m, *[f"{fmt(per[n].value)} ({fmt(per[n].ci_low)} … {fmt(per[n].ci_high)})" for n in counts]]
             for m, per in strata.items()]  # fmt: skip
    return markdown_table(header, table)


TRIAL_COLUMNS = ("method", "trials", "forward_speed_mean", "ci_low", "ci_high", "over_cpg", "over_cpg_ci_low",
                 "over_cpg_ci_high", "over_cold", "over_cold_ci_low", "over_cold_ci_high")  # fmt: skip
TRIAL_SUMMARY_COLUMNS = ("method", "budgets", "forward_speed_mean", "ci_low", "ci_high", "over_cold",
                         "over_cold_ci_low", "over_cold_ci_high")  # fmt: skip


def _ratio(gains: dict, key: tuple[str, str]) -> tuple[float, float, float]:
    """A speed ratio and its CI from the gain rows (``nan`` where that pair was not compared)."""
    g = gains.get(key)
    return (1 + g["gain_mean"], 1 + g["ci_low"], 1 + g["ci_high"]) if g else (np.nan,) * 3


def trial_rows(labels: dict[str, tuple[str, int | None]], summary: dict[str, dict[str, Estimate]],
               gain_rows: list[dict]) -> list[dict]:  # fmt: skip
    """``trials.csv``: per trial method and budget, the mean forward speed with its CI, and its speed ratios to the
    one-for-all gait (``cpg``) and to the cold per-module search at the same budget (``trials_cmaes@K``)."""
    gains = {(g["method"], g["reference"]): g for g in gain_rows}
    rows = []
    for label, (method, k) in labels.items():
        if k is None:
            continue
        mean = summary[label]["mean"]
        cpg, cold = _ratio(gains, (label, "cpg")), _ratio(gains, (label, f"trials_cmaes@{k}"))
        rows.append(dict(zip(TRIAL_COLUMNS, (method, k, mean.value, mean.ci_low, mean.ci_high, *cpg, *cold),
                             strict=True)))  # fmt: skip
    return rows


def trial_means(labels: dict[str, tuple[str, int | None]], scores: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each trial method's scores averaged over the budgets of :data:`~m2r_gym.evaluation.methods.SUMMARY_TRIALS`
    it was run at, episode by episode (a method's one number; empty where it ran at none of them)."""
    from m2r_gym.evaluation.methods import SUMMARY_TRIALS

    runs: dict[str, list[np.ndarray]] = {}
    for label, (method, k) in labels.items():
        if k in SUMMARY_TRIALS:
            runs.setdefault(method, []).append(scores[label])
    return {m: np.mean(v, axis=0) for m, v in runs.items()}


def trial_summary_rows(summary: dict[str, dict[str, Estimate]], gain_rows: list[dict],
                       used: Sequence[int]) -> list[dict]:  # fmt: skip
    """``trials_summary.csv``: each trial method's mean speed over the summary budgets it ran at (``used``), and
    its ratio to the cold search's."""
    gains = {(g["method"], g["reference"]): g for g in gain_rows}
    budgets = " ".join(map(str, used))
    return [dict(zip(TRIAL_SUMMARY_COLUMNS, (m, budgets, e["mean"].value, e["mean"].ci_low, e["mean"].ci_high,
                                             *_ratio(gains, (m, "trials_cmaes"))), strict=True))
            for m, e in summary.items()]  # fmt: skip


def _times(r: float) -> str:
    return "" if np.isnan(r) else f"{r:.2f}×"


def trials_markdown(rows: list[dict], summary_rows: list[dict]) -> str:
    """The trial budget's section of ``results.md``: speed against trials per method, and each method's mean."""
    budgets = sorted({r["trials"] for r in rows})
    by = {(r["method"], r["trials"]): r for r in rows}
    methods = list(dict.fromkeys(r["method"] for r in rows))
    cells = [[m, *[f"{by[m, k]['forward_speed_mean']:.4f} ({_times(by[m, k]['over_cpg'])})" if (m, k) in by else ""
                   for k in budgets]] for m in methods]  # fmt: skip
    out = ["## Trials on the evaluated assembly", "",
           "Mean forward speed [m/s] after K trial episodes on the assembly (its ratio to the one-for-all gait, "
           "cpg); the gait committed to is the fastest of the K trials (the method's start gait at K = 0); "
           "trials.csv has every CI and the ratio to the cold per-module search at the same K:", "",
           markdown_table(["method", *[f"K = {k}" for k in budgets]], cells), ""]  # fmt: skip
    if summary_rows:
        lines = [[r["method"], f"{r['forward_speed_mean']:.4f} ({r['ci_low']:.4f} … {r['ci_high']:.4f})",
                  "" if np.isnan(r["over_cold"]) else
                  f"{r['over_cold']:.2f}× ({r['over_cold_ci_low']:.2f}× … {r['over_cold_ci_high']:.2f}×)"]
                 for r in summary_rows]  # fmt: skip
        out += [
            f"Mean over K ∈ {{{', '.join(summary_rows[0]['budgets'].split())}}} (the budgets run), with its "
            "ratio to the cold search's (paired bootstrap over assemblies):",
            "",
            markdown_table(["method", "mean speed [m/s] (95 % CI)", "÷ trials_cmaes (95 % CI)"], lines),
            "",
        ]
    return "\n".join(out)


def plot_trials(rows: list[dict], path: Path) -> None:
    """Speed against trials (log axis; K = 0 drawn at 0.5), one line per method with its 95 % CI band."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for method in dict.fromkeys(r["method"] for r in rows):
        own = sorted((r for r in rows if r["method"] == method), key=lambda r: r["trials"])
        k = np.array([max(r["trials"], 0.5) for r in own])
        ax.plot(k, [r["forward_speed_mean"] for r in own], "o-", label=method)
        ax.fill_between(k, [r["ci_low"] for r in own], [r["ci_high"] for r in own], alpha=0.15)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("trial episodes on the assembly, K (K = 0 at 0.5)")
    ax.set_ylabel("forward speed [m/s]")
    ax.set_title("Locomotion-v0: a gait in K trials (mean, 95 % CI)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _color(method: str) -> str:
    return LEARNED_COLORS.get(method, ANALYTIC_COLOR)


def plot_bars(
    rows: list[dict], path: Path, title: str, key: str = "rms_error_mean", label: str = "RMS tracking error [rad]",
    log: bool = True,
) -> None:  # fmt: skip
    """The mean of ``key`` per method with its bootstrap CI (``ci_low``, ``ci_high``)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.8))
    names = [r["method"] for r in rows]
    means = np.array([r[key] for r in rows])
    err = np.array([[m - r["ci_low"] for m, r in zip(means, rows, strict=True)],
                    [r["ci_high"] - m for m, r in zip(means, rows, strict=True)]])  # fmt: skip
    ax.bar(names, means, yerr=err, capsize=4, color=[_color(n) for n in names])
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(label)
    ax.set_title(title)
    ax.tick_params(axis="x", rotation=30)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_profiles(profiles: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], taus: np.ndarray, path: Path) -> None:
    """Performance profiles: the fraction of assemblies whose mean RMS error is at most τ, with CIs."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for method, (frac, lo, hi) in profiles.items():
        base = method.removesuffix("_paper")
        style = "-" if method in LEARNED_COLORS else ("--" if method.endswith("_paper") else ":")
        color = LEARNED_COLORS.get(method) or PROFILE_COLORS.get(base, "C7")
        wide = {"lw": 3.5, "alpha": 0.6, "zorder": 1} if method in LEARNED_COLORS else {"lw": 1.5, "zorder": 2}
        ax.plot(taus, frac, style, color=color, label=method, **wide)  # learned methods wide, underneath
        ax.fill_between(taus, lo, hi, color=color, alpha=0.12)
    ax.set_xscale("log")
    ax.set_xlabel("τ: RMS tracking error [rad]")
    ax.set_ylabel("fraction of assemblies with error ≤ τ")
    ax.set_title("Performance profiles, held-out assemblies (95 % CIs)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_example(episodes: dict[str, list[list[TrackEpisode]]], dt: float, path: Path, methods: Sequence[str]) -> None:
    """The first held-out episode's largest joint error over time, for ``methods``."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for method, style in zip(methods, ("-", "--", ":", "-."), strict=False):
        if method in episodes:
            err = episodes[method][0][0].errors
            ax.plot(np.arange(len(err)) * dt, np.abs(err).max(axis=1), style, label=method)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("max joint error [rad]")
    ax.set_yscale("log")
    ax.set_title("First held-out episode")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
