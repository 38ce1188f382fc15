"""Every Python block of README.md and docs/*.md runs as written (each file's blocks in a fresh process,
one after another, in an empty working folder)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [p for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))] if "```python" in p.read_text()]


def blocks(page: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), re.M | re.S)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_python_block_runs(page, tmp_path):
    code = "\n".join(f"exec(compile({b!r}, '{page.name} block {k}', 'exec'), {{}})" for k, b in enumerate(blocks(page)))
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]


def test_the_pages_with_code_are_found():
    assert {p.name for p in PAGES} >= {"README.md", "integrations.md"} and all(blocks(p) for p in PAGES)
