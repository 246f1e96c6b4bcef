"""The comparison as text: what ``flexhdp compare`` prints.

:func:`format_comparison` writes, per agent, the verdict, the bit-identity of the trials, the
configuration differences and a table of both metrics (medians with their intervals, the
difference A - B, ``P(A>B)``, U, the raw and Holm-adjusted p-values) and one of the reliable
statistics (the IQMs and P(A>B) with their intervals); then the agents found on
one side only, the recorded differences between the manifests and the overall verdict.
"""

from __future__ import annotations

import math
import textwrap

from flexhdp.comparison.directories import AgentComparison, StudyComparison
from flexhdp.comparison.statistics import METRICS, Interval

__all__ = ["format_comparison"]


def _num(x: float) -> str:
    if not math.isfinite(x):
        return str(x)
    return f"{x:.1f}" if abs(x) >= 0.05 or x == 0 else f"{x:.3g}"


def _p(x: float) -> str:
    return f"{x:.3g}"


def _band(i: Interval) -> str:
    return f"{_num(i.estimate)} [{_num(i.low)}, {_num(i.high)}]"


def _table(rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[j]) for r in rows) for j in range(len(rows[0]))]
    lines = []
    for k, r in enumerate(rows):
        lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
        if k == 0:
            lines.append("  " + "  ".join("-" * w for w in widths))
    return [ln.rstrip() for ln in lines]


def _reliable_rows(ac: AgentComparison, pct: str) -> list[list[str]]:
    """The IQMs and the probability of improvement of each metric, with their intervals."""
    rows = [["metric", f"IQM A [{pct}]", f"IQM B [{pct}]", f"P(A>B) [{pct}]"]]
    for m, s in ac.metrics.items():
        p = s.prob_improvement
        rows.append(
            [m, _band(s.iqm_a), _band(s.iqm_b), f"{p.estimate:.2f} [{p.low:.2f}, {p.high:.2f}]"]
        )
    return rows


def _identity_line(ac: AgentComparison) -> str:
    """Whether the agent's common trials are bit-identical."""
    if ac.bit_identical:
        ident = f"yes, all {ac.common_trials} trials (every return equal to the last bit)"
    else:
        n = ac.metrics["final"]
        ident = f"no, {ac.identical_trials} of {ac.common_trials} common trials identical"
        if not n.n_a == n.n_b == ac.common_trials:
            ident += f" (A has {n.n_a} trials, B {n.n_b})"
    return f"  bit-identical: {ident}"


def _configuration_line(ac: AgentComparison) -> str:
    """Whether the agent's two configurations differ, and in which keys (the first six)."""
    if ac.config_differences is None:
        return "  configuration: not compared (config.toml missing or unreadable)"
    if not ac.config_differences:
        return "  configuration: identical"
    shown = ", ".join(ac.config_differences[:6])
    more = len(ac.config_differences) - 6
    return f"  configuration differs: {shown}" + (f" (+{more})" if more > 0 else "")


def _test_rows(ac: AgentComparison, pct: str) -> list[list[str]]:
    """The medians, their difference and the Holm-corrected test of each metric."""
    rows = [
        [
            "metric",
            "n A",
            "n B",
            f"median A [{pct}]",
            f"median B [{pct}]",
            f"A - B [{pct}]",
            "P(A>B)",
            "U",
            "p",
            "p (Holm)",
            "verdict",
        ]
    ]
    for m, s in ac.metrics.items():
        rows.append(
            [
                m,
                str(s.n_a),
                str(s.n_b),
                _band(s.median_a),
                _band(s.median_b),
                _band(s.difference),
                f"{s.prob_a_greater:.2f}",
                f"{s.statistic:g}",
                _p(s.p_value),
                _p(ac.adjusted_p[m]),
                "differ" if ac.differ[m] else "agree",
            ]
        )
    return rows


def _agent_lines(ac: AgentComparison, pct: str) -> list[str]:
    """One agent's section: its verdict, bit identity, configuration and both tables."""
    return [
        f"{ac.agent}: {ac.verdict.upper()}",
        _identity_line(ac),
        _configuration_line(ac),
        *_table(_test_rows(ac, pct)),
        *_table(_reliable_rows(ac, pct)),
        "",
    ]


def _machine_lines(result: StudyComparison) -> list[str]:
    """What the two manifests record of their machines, and where they differ."""
    lines = []
    if not any(result.provenance_recorded):
        lines.append(
            "machines: neither manifest records the CPU, BLAS or numpy/numba targets (written "
            "by an older flexhdp, or missing)"
        )
    if result.provenance:
        lines.append("recorded differences between the manifests (A | B):")
        lines += [f"  {f}: {va} | {vb}" for f, va, vb in result.provenance]
    else:
        lines.append("recorded differences between the manifests: none")
    return lines


def _verdict_line(result: StudyComparison) -> str:
    """The family-wise verdict over every agent compared."""
    differ = [ac.agent for ac in result.agents if ac.verdict == "differ"]
    if differ:
        return f"verdict: DIFFER at family-wise level {result.alpha:g}: {', '.join(differ)}"
    return (
        f"verdict: AGREE at family-wise level {result.alpha:g} "
        f"({len(result.agents)} agent(s) compared)"
    )


def format_comparison(result: StudyComparison) -> str:
    """The comparison as the text ``flexhdp compare`` prints."""
    pct = f"{result.confidence * 100:g} %"
    method = (
        f"Test: {result.test} per agent and metric on the per-trial numbers, Holm-corrected "
        f"over {result.n_tests} tests, family-wise level alpha = {result.alpha:g}. Medians "
        f"with {pct} percentile bootstrap intervals ({result.n_resamples} resamples, seed "
        f"{result.seed}). Beside them the reliable statistics of Agarwal et al. (NeurIPS "
        f"2021): interquartile means (IQM) and the probability of improvement P(A>B), with "
        f"{pct} stratified-bootstrap intervals."
    )
    lines = [f"A: {result.dir_a}", f"B: {result.dir_b}", *textwrap.wrap(method, 96), ""]
    for ac in result.agents:
        lines += _agent_lines(ac, pct)
    tested = {m for ac in result.agents for m in ac.metrics}
    described = [f"{k} = {v} of each trial" for k, v in METRICS.items() if k in tested]
    lines.append("metrics: " + "; ".join(described))
    for side, names in (("A", result.only_a), ("B", result.only_b)):
        if names:
            lines.append(f"only in {side} (not compared): {', '.join(names)}")
    lines += ["", *_machine_lines(result), "", _verdict_line(result)]
    return "\n".join(lines)
