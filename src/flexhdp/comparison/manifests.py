"""What two results directories record about how they were made, and where it differs.

``manifest.json`` records the machine and the software of a run (:mod:`flexhdp.provenance`:
the git commit, python and the platform, CPU model and SIMD flags, BLAS, numpy's and numba's
CPU targets, libc, environment variables, package versions); :func:`provenance_differences`
lists the recorded facts that differ between two manifests, rendered as text, with
"not recorded" where a manifest lacks one. When the
returns of a rerun part ways from the original, these are the candidate causes.
``config.toml`` records each agent's configuration; :func:`agent_config_differences` lists
the keys of one agent that differ between two of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexhdp.config import config_from_dict, config_to_dict

__all__ = ["NOT_RECORDED", "agent_config_differences", "has_provenance", "provenance_differences"]

NOT_RECORDED = "not recorded"
_RUNS = "CPU models of the runs"


def _get(d: Any, *keys: Any) -> Any:
    for k in keys:
        in_map = isinstance(d, Mapping) and k in d
        in_list = isinstance(d, list) and isinstance(k, int) and -len(d) <= k < len(d)
        if not (in_map or in_list):
            return None
        d = d[k]
    return d


def has_provenance(manifest: Mapping[str, Any] | None) -> bool:
    """Whether a manifest records the machine (written with :mod:`flexhdp.provenance`)."""
    return isinstance(_get(manifest, "environment", "provenance"), Mapping)


def _text(value: Any) -> str:
    if value is None:
        return NOT_RECORDED
    if isinstance(value, list):
        return " ".join(str(v) for v in value) if value else "none"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}={v}" for k, v in sorted(value.items())) if value else "none"
    return str(value)


def _blas_text(libs: Any) -> str | None:
    if not isinstance(libs, list):
        return None
    parts = sorted(
        f"{_get(lib, 'internal_api')} {_get(lib, 'version')} ({_get(lib, 'architecture')}, "
        f"{_get(lib, 'num_threads')} thread(s))"
        for lib in libs
        if isinstance(lib, Mapping)
    )
    return "; ".join(parts) if parts else "none"


def _session_machines(manifest: Mapping[str, Any] | None) -> str | None:
    sessions = _get(manifest, "timings", "sessions")
    if not isinstance(sessions, list):
        return None
    models = [_get(s, "provenance", "cpu", "model") for s in sessions]
    known = list(dict.fromkeys(str(m) for m in models if m is not None))
    return " + ".join(known) if known else None


def _provenance_fields(manifest: Mapping[str, Any] | None) -> dict[str, str]:
    env = _get(manifest, "environment")
    prov = _get(env, "provenance")
    fields: dict[str, Any] = {
        "git commit": _get(env, "git", "commit"),
        "git tree modified": _get(env, "git", "dirty"),
        "python": _get(prov, "python", "version") or _get(env, "python"),
        "platform": _get(env, "host", "platform"),
        "CPU model": _get(prov, "cpu", "model"),
        "CPU SIMD flags": _get(prov, "cpu", "simd_flags"),
        _RUNS: _session_machines(manifest),
        "BLAS": _blas_text(_get(prov, "blas")),
        "numpy CPU features": _get(prov, "numpy", "enabled"),
        "numba CPU": _get(prov, "numba", "cpu_name"),
        "libc": (
            None
            if _get(prov, "libc", "name") is None
            else f"{_get(prov, 'libc', 'name')} {_get(prov, 'libc', 'version')}"
        ),
        "environment variables": _get(prov, "env"),
    }
    packages = _get(env, "packages")
    if isinstance(packages, Mapping):
        for name, version in sorted(packages.items()):
            fields[f"package {name}"] = "not installed" if version is None else version
    return {k: _text(v) for k, v in fields.items()}


def provenance_differences(
    manifest_a: Mapping[str, Any] | None, manifest_b: Mapping[str, Any] | None
) -> list[tuple[str, str, str]]:
    """The recorded machine and software facts that differ between two manifests.

    Parameters
    ----------
    manifest_a, manifest_b : mapping or None
        Contents of ``manifest.json`` (None: absent or unreadable). Manifests written before
        :mod:`flexhdp.provenance` existed lack the machine fields; these count as
        "not recorded", not as a difference, when both lack them.

    Returns
    -------
    list of (field, value in A, value in B)
    """
    fa, fb = _provenance_fields(manifest_a), _provenance_fields(manifest_b)
    out = []
    for key in list(dict.fromkeys([*fa, *fb])):
        va, vb = fa.get(key, NOT_RECORDED), fb.get(key, NOT_RECORDED)
        if key == _RUNS and " + " not in va + vb:
            continue  # one machine per side: the same as "CPU model"
        if va != vb:
            out.append((key, va, vb))
    return out


def agent_config_differences(
    a: Mapping[str, Any] | None, b: Mapping[str, Any] | None, agent: str
) -> list[str] | None:
    """The configuration keys of one agent that differ between two study configurations.

    Parameters
    ----------
    a, b : mapping or None
        Contents of the two ``config.toml`` (None: absent or unreadable).
    agent : str

    Returns
    -------
    list of str or None
        Dotted keys (``section.key``; entries of a list of tables by index) whose values
        differ or are present on one side only, sorted; None when either configuration is
        missing or lacks the agent.
    """
    try:
        ca = a["agents"][agent] if a is not None else None
        cb = b["agents"][agent] if b is not None else None
    except (KeyError, TypeError):
        return None
    if ca is None or cb is None:
        return None
    fa, fb = _flatten(_with_defaults(ca)), _flatten(_with_defaults(cb))
    return [k for k in sorted(set(fa) | set(fb)) if fa.get(k, _MISSING) != fb.get(k, _MISSING)]


_MISSING = object()


def _with_defaults(cfg: Mapping[str, Any]) -> Mapping[str, Any]:
    """``cfg`` with every key it leaves out at its default, where this version can read it.

    A configuration written before a key existed then compares equal to one that gives the key
    its default, which reproduces the older behaviour. One this version cannot read (a key it
    does not know) is compared as written.
    """
    try:
        return config_to_dict(config_from_dict(cfg))
    except (TypeError, ValueError):
        return cfg


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, Mapping):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(d, list) and any(isinstance(v, Mapping) for v in d):
        out = {}
        for i, v in enumerate(d):
            out.update(_flatten(v, f"{prefix}.{i}"))
        return out
    return {prefix: d}
