"""The report's section of the task's reference returns: what the agents are measured against.

Do nothing, the best PD altitude controller and the open-loop optimum of each task
(:mod:`flexhdp.reference`, read from ``bounds.json``), the dynamic-programming cross-check of
the optimum where there is one, and the PD controller under each agent's final exploration.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from flexhdp.report.summary import format_return

__all__ = ["references_section"]


def _band(median: float | None, low: float | None, high: float | None) -> str:
    return f"{format_return(median)} [{format_return(low)}, {format_return(high)}]"


def references_section(refs: Mapping[str, Any] | None) -> list[str]:
    """Do nothing, PD and optimal control per task, and the PD controller under exploration."""
    lines = ["", "## Reference returns of the task", ""]
    if not refs:
        return [*lines, "Not computed.", ""]
    lines += [
        "Same plant, reward, start state and episode length as the training episodes "
        "(quadrotor, 2D and 3D: at rest and level 1 m below the goal, z = -9 m, 150 steps; "
        "pendulum: hanging down at rest, 100 steps), computed by stepping the environment:",
        "",
        "| Task | Do nothing (a = 0) | Best PD altitude controller | Optimal control (open loop) |",
        "|---|---|---|---|",
    ]
    dp_lines = []
    for key, bounds in refs.get("tasks", {}).items():
        task = json.loads(key)
        name = task["id"] + (f" {task['kwargs']}" if task["kwargs"] else "")
        lines += _task_rows(name, bounds)
        if "error" not in bounds and bounds.get("dynamic_programming"):
            dp_lines.append(_dynamic_programming_line(name, bounds))
    if dp_lines:
        lines += ["", "Cross-check of the optimum by dynamic programming:", "", *dp_lines]
    lines += _exploration_rows(refs.get("exploration", {}))
    lines += [
        "",
        "The optimal return is the best found over the whole action sequence: on the "
        "quadrotor by L-BFGS-B (adjoint gradient), started from the do-nothing and the PD "
        "sequences; on the pendulum by box-limited iLQR, started from the DP policy and from "
        "grid-free swing-up guesses (the open-loop gradient is too ill-conditioned over the "
        "upright hold for L-BFGS-B). Since the plant is deterministic and the start fixed, no "
        "policy can earn more than the true optimum, and the value shown is a tight lower "
        "estimate of it (quadrotor: restarts from perturbed optima do not improve it; "
        "pendulum: dynamic programming over all policies agrees within its grid error).",
        "",
    ]
    return lines


def _task_rows(name: str, b: Mapping[str, Any]) -> list[str]:
    """A task's row of the table (and a warning row where an optimiser check failed)."""
    if "error" in b:
        return [f"| {name} | — | — | not available: {b['error']} |"]
    if b.get("pd") is None or b.get("pd_gains") is None:
        pd = "— (the task has no altitude)"
    else:
        kp, kd = b["pd_gains"]
        pd = f"{format_return(b['pd'])} (k_p = {kp:g}, k_d = {kd:g})"
    method = b.get("optimizer", {}).get("method", "L-BFGS-B, adjoint gradient")
    rows = [
        f"| {name} | {format_return(b['do_nothing'])} | {pd} "
        f"| {format_return(b['optimal'])} ({method}; "
        f"{'stays in bounds' if b['optimal_in_bounds'] else 'LEAVES THE BOUNDS'}) |"
    ]
    failed = [k for k, ok in b.get("checks", {}).items() if not ok]
    if failed:
        rows.append(f"| WARNING: optimiser check failed: {', '.join(failed)} | | | |")
    return rows


def _dynamic_programming_line(name: str, b: Mapping[str, Any]) -> str:
    """The dynamic-programming cross-check of a task's optimum."""
    dp = b["dynamic_programming"]
    g = dp["grid"]
    return (
        f"- {name}: dynamic programming on a {g['n_theta']} x {g['n_rate']} "
        f"(theta, thetadot) grid (|thetadot| <= {g['rate_limit']:g} rad/s) with "
        f"{g['n_actions']} voltages gives V_0(s_0) = {format_return(dp['value'])}, "
        f"{abs(dp['value'] - b['optimal']) / abs(b['optimal']):.2%} from the optimal "
        f"return (tolerance {dp['tolerance']:.1%}, the grid's interpolation error); its "
        f"policy earns {format_return(dp['policy_return'])}."
    )


def _exploration_rows(explore: Mapping[str, Any]) -> list[str]:
    """The PD controller under each agent's final exploration (none: no rows)."""
    if not explore:
        return []
    lines = [
        "",
        "The training returns are earned with exploration: every j-th action is "
        "perturbed by N(0, (fraction x limit)^2) (Section V.D). What the PD controller "
        "above (with a pitch-attitude term, and on the 3D task the same term on roll, gains "
        "tuned on the noisy task) earns under "
        "each agent's final exploration, over 64 noisy episodes, with the same return "
        "convention (rho of the controller's own action):",
        "",
        "| Agent | Exploration (final phase) | PD under that exploration: median "
        "[32nd, 68th] | Gains (k_p, k_d, k_theta, k_thetadot) |",
        "|---|---|---|---|",
    ]
    for agent, e in explore.items():
        st = e["settings"]
        where = f"j = {st['interval']}, {', '.join(st['actions'])} perturbed"
        if "error" in e:
            lines.append(f"| {agent} | {where} | not available: {e['error']} | — |")
            continue
        gains = ", ".join(f"{g:g}" for g in e["gains"])
        lines.append(f"| {agent} | {where} | {_band(e['median'], e['low'], e['high'])} | {gains} |")
    return lines
