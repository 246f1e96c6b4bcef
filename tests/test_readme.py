"""The README's Python example runs as printed."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # the examples save files where they run
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks, "the README has no Python example"
    for block in blocks:
        namespace: dict[str, object] = {}
        exec(compile(block, str(README), "exec"), namespace)
        if "flexhdp.MLAC" in block:  # the front door: 20 episodes, then 10 more after a load
            assert namespace["agent"].episodes_done == 30  # type: ignore[attr-defined]
            assert (tmp_path / "ffa.npz").is_file()
    result = namespace["result"]
    assert len(result.returns) == 20  # type: ignore[attr-defined]
