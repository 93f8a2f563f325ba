"""README's Python blocks run as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


@pytest.mark.slow
@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_the_readme_python_runs(code, prepared, handovers, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # what a block writes (videos, say) goes to a scratch folder
    exec(compile(code, str(README), "exec"), {"__name__": "readme"})  # noqa: S102 - our own README
