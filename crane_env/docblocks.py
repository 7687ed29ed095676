"""Replace a generated block of README.md: the text between ``<!-- BEGIN name -->`` and ``<!-- END name -->``.

The benchmark and evaluation scripts call :func:`update_readme_block` so that every figure the README quotes
is written by the script that measured it.
"""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def update_readme_block(name: str, markdown: str, readme: Path = README) -> bool:
    """Write ``markdown`` into the block ``name`` of the README; returns False if the README has no such block."""
    text = readme.read_text()
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), flags=re.S)
    if not pattern.search(text):
        return False
    new = pattern.sub(lambda _: f"{begin}\n{markdown.strip()}\n{end}", text)
    readme.write_text(new)
    return True
