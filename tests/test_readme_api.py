"""The README's Python API example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).parents[1] / "README.md"


def api_example() -> str:
    text = README.read_text(encoding="utf-8")
    section = text[text.index("\n## Python API\n") :]
    section = section[: section.index("\n## ", 1)]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1
    return blocks[0]


def test_the_python_api_section_follows_exit_codes():
    headings = re.findall(r"^## (.+)$", README.read_text(encoding="utf-8"), flags=re.M)
    assert headings[headings.index("Exit codes and failures") + 1] == "Python API"


def test_the_readme_example_runs(capsys):
    exec(compile(api_example(), str(README), "exec"), {})  # noqa: S102 - the README's own code
    out = capsys.readouterr().out
    assert "ed-cbba" in out and "vs_baseline_pct" in out
