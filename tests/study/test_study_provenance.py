"""flexhdp.provenance: the software and the machine facts in manifest.json, per run."""

from __future__ import annotations

import json

import numpy as np

from flexhdp import provenance, results
from flexhdp.experiment import run_study

X86 = """processor\t: 0
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz
flags\t\t: fpu sse sse2 pni ssse3 fma sse4_1 sse4_2 popcnt avx f16c avx2 avx512f avx512dq \
avx512bw avx512vl avx512_vnni sha_ni

processor\t: 1
model name\t: Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz
flags\t\t: fpu sse
"""
ARM = """processor\t: 0
BogoMIPS\t: 243.75
Features\t: fp asimd evtstrm aes pmull sha1 sha2 crc32 atomics fphp asimdhp asimddp sve
CPU implementer\t: 0x41
"""


def _check_types(p):
    assert set(p) == {"cpu", "blas", "numpy", "numba", "libc", "python", "env"}
    cpu = p["cpu"]
    assert cpu["model"] is None or isinstance(cpu["model"], str)
    assert cpu["simd_flags"] is None or (
        isinstance(cpu["simd_flags"], list) and set(cpu["simd_flags"]) <= set(provenance.SIMD_FLAGS)
    )
    assert isinstance(cpu["source"], str)
    assert isinstance(p["blas"], list) and p["blas"]  # numpy's own BLAS at least
    for lib in p["blas"]:
        assert isinstance(lib["internal_api"], str) and isinstance(lib["filepath"], str)
        assert isinstance(lib["num_threads"], int)
        assert lib.get("version") is None or isinstance(lib["version"], str)
        assert lib.get("architecture") is None or isinstance(lib["architecture"], str)
    assert p["numpy"]["version"] == np.__version__
    for key in ("baseline", "dispatch", "enabled"):
        assert all(isinstance(f, str) for f in p["numpy"][key])
    assert isinstance(p["numba"]["cpu_name"], str) and p["numba"]["cpu_name"]
    assert isinstance(p["numba"]["cpu_features"], (list, str))
    assert set(p["libc"]) == {"name", "version"}
    assert isinstance(p["python"]["implementation"], str)
    assert isinstance(p["python"]["version"], str)
    assert set(p["env"]) <= set(provenance.ENV_VARS)
    assert all(isinstance(v, str) for v in p["env"].values())


def test_collect_gives_the_documented_fields_and_types(monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    monkeypatch.delenv("NPY_DISABLE_CPU_FEATURES", raising=False)
    p = provenance.collect()
    _check_types(p)
    assert p["env"]["OPENBLAS_CORETYPE"] == "Haswell"
    assert "NPY_DISABLE_CPU_FEATURES" not in p["env"]
    json.dumps(p)  # serialisable as it is


def test_cpuinfo_of_x86_and_arm(tmp_path):
    (tmp_path / "x86").write_text(X86)
    cpu = provenance.cpu_info(tmp_path / "x86")
    assert cpu["model"] == "Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz"
    assert cpu["simd_flags"] == [
        "sse2",
        "sse3",  # "pni" in /proc/cpuinfo
        "ssse3",
        "sse4_1",
        "sse4_2",
        "popcnt",
        "avx",
        "f16c",
        "fma",
        "avx2",
        "avx512f",
        "avx512dq",
        "avx512bw",
        "avx512vl",
        "avx512_vnni",
    ]
    assert cpu["source"] == str(tmp_path / "x86")
    (tmp_path / "arm").write_text(ARM)
    cpu = provenance.cpu_info(tmp_path / "arm")
    assert cpu["simd_flags"] == ["asimd", "asimdhp", "asimddp", "fphp", "sve"]
    assert cpu["model"] is None  # this file names no model


def test_collect_without_proc_cpuinfo(monkeypatch, tmp_path):
    monkeypatch.setattr(provenance, "CPUINFO", tmp_path / "absent")
    p = provenance.collect()
    _check_types(p)
    assert p["cpu"]["source"] == "platform"
    # the flags come from numpy's runtime detection, in the names of /proc/cpuinfo
    enabled = set(p["numpy"]["enabled"])
    flags = p["cpu"]["simd_flags"]
    assert ("AVX2" in enabled) == ("avx2" in flags) and ("SSE42" in enabled) == ("sse4_2" in flags)
    # an unreadable file and no numpy features: no flags rather than an error
    cpu = provenance.cpu_info(tmp_path / "absent", numpy_enabled=None)
    assert cpu["simd_flags"] is None and cpu["source"] == "platform"


def test_the_manifest_records_the_machine_of_every_run(tmp_path, configs, monkeypatch):
    cfg = {"paper-ffa": configs["paper-ffa"]}
    run_study(cfg, tmp_path, trials=2, root_seed=3, n_jobs=1, progress=False)
    m = results.read_json(tmp_path / results.MANIFEST)
    _check_types(m["environment"]["provenance"])
    (session,) = m["timings"]["sessions"]
    assert session["provenance"] == m["environment"]["provenance"]

    # resumed on another machine: both machines are recorded, the latest one on top
    other = provenance.collect()
    other["cpu"] = {"model": "Other CPU", "simd_flags": ["sse2"], "source": "platform"}
    monkeypatch.setattr(provenance, "collect", lambda: other)
    results.trial_path(tmp_path, "paper-ffa", 1).unlink()
    run_study(cfg, tmp_path, trials=2, root_seed=3, n_jobs=1, progress=False)
    m = results.read_json(tmp_path / results.MANIFEST)
    first, second = m["timings"]["sessions"]
    assert first["provenance"]["cpu"] == session["provenance"]["cpu"]
    assert second["provenance"]["cpu"]["model"] == "Other CPU"
    assert m["environment"]["provenance"]["cpu"]["model"] == "Other CPU"
    assert second["trials_run"] == 1


def test_environment_info_has_versions():
    info = provenance.environment_info()
    assert info["packages"]["numpy"] == np.__version__
    assert info["host"]["cpu_count"] >= 1
    assert results.environment_info is provenance.environment_info
