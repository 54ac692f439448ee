"""Every ```python block of the README and docs/ runs, in order per file, as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_python_examples_run(path, monkeypatch):
    monkeypatch.chdir(ROOT)
    blocks = BLOCK.findall(path.read_text(encoding="utf-8"))
    namespace: dict[str, object] = {"__name__": "__doc_example__"}
    for code in blocks:
        exec(compile(code, str(path), "exec"), namespace)


def test_readme_has_examples():
    assert BLOCK.findall((ROOT / "README.md").read_text(encoding="utf-8"))
