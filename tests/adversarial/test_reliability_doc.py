"""Every test that docs/reliability.md cites exists (the doc cannot drift from the suite)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "reliability.md"


def _citations() -> list[tuple[str, str | None]]:
    cites: list[tuple[str, str | None]] = []
    for line in DOC.read_text().splitlines():
        current: str | None = None
        for token in re.findall(r"`([^`]+)`", line):
            m = re.fullmatch(r"((?:tests/)?[\w/]+\.py)?(?:::(\w+))?", token)
            if not m or not (m.group(1) or m.group(2)):
                continue
            path, name = m.group(1), m.group(2)
            if path:
                if not path.startswith("tests/"):
                    path = next(str(p.relative_to(ROOT)) for p in ROOT.glob(f"tests/**/{path}"))
                current = path
            if current is None:
                continue
            cites.append((current, name))
    return cites


def test_every_cited_test_exists() -> None:
    cites = _citations()
    assert len(cites) > 40
    missing = []
    for path, name in cites:
        file = ROOT / path
        if not file.is_file():
            missing.append(path)
        elif name and not re.search(rf"^\s*def {name}\b", file.read_text(), re.M):
            missing.append(f"{path}::{name}")
    assert not missing, missing
