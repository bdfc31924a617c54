"""docs/network.md's study tables are what the study commands wrote: each Markdown file
in docs/network/ is rendered again from its CSV, and docs/network.md quotes its table
verbatim (so that a regenerated study cannot leave stale numbers in the page)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mrms.studies.network import NETWORK_STUDIES
from mrms.studies.network_report import network_markdown, read_network_csv

DOCS = Path(__file__).resolve().parents[2] / "docs"


@pytest.mark.parametrize("study", NETWORK_STUDIES)
def test_markdown_is_the_rendering_of_the_csv(study: str) -> None:
    md = (DOCS / "network" / f"network-{study}.md").read_text(encoding="utf-8")
    rows = read_network_csv(DOCS / "network" / f"network-{study}.csv")
    assert network_markdown(rows, study, command=f"mrms scaling {study} --out DIR") == md
    assert (DOCS / "network" / f"network-{study}.png").stat().st_size > 10_000


@pytest.mark.parametrize("study", NETWORK_STUDIES)
def test_the_page_quotes_the_table(study: str) -> None:
    page = (DOCS / "network.md").read_text(encoding="utf-8")
    md = (DOCS / "network" / f"network-{study}.md").read_text(encoding="utf-8")
    table = [line for line in md.splitlines() if line.startswith("|")]
    assert len(table) > 3
    assert "\n".join(table) in page
    assert f"![{study} study](network/network-{study}.png)" in page


#: The page's section of each study (its heading starts so).
SECTIONS = {"delay": "Constant delay", "loss": "Packet loss", "dwell": "Switching",
            "trigger": "Event-triggered sending"}


def _significant(text: str) -> int:
    return len(text.replace(".", "").lstrip("0"))


@pytest.mark.parametrize("study", NETWORK_STUDIES)
def test_the_prose_numbers_are_the_tables(study: str) -> None:
    """Every measured number the page's prose quotes in a study's section (two or more
    significant digits; ``ms`` read as 1e-3 s; ratios, marked ``×`` or ``times``, and code
    left out) is a value of that study's table at the prose's precision, so that a
    regenerated study cannot leave a stale sentence behind."""
    import re

    page = (DOCS / "network.md").read_text(encoding="utf-8")
    sections = [s for s in re.split(r"^### ", page, flags=re.M)
                if s.startswith(SECTIONS[study]) and "Regenerate:" in s]
    assert len(sections) == 1, f"no single section {SECTIONS[study]!r} in docs/network.md"
    md = (DOCS / "network" / f"network-{study}.md").read_text(encoding="utf-8")
    values = [float(v) for v in re.findall(r"(?<![\w.])\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])", md)]
    prose = "\n".join(line for line in sections[0].splitlines() if not line.startswith("|"))
    prose = re.sub(r"`[^`]*`", "", prose)
    quoted, missing = 0, []
    for m in re.finditer(r"(?<![\w.\-–])(\d+\.\d+)(?![\w.])( ?ms| ?×| times)?", prose):
        unit = (m.group(2) or "").strip()
        digits = _significant(m.group(1))
        if unit in ("×", "times") or digits < 2:
            continue
        x = float(m.group(1)) / (1000.0 if unit == "ms" else 1.0)
        quoted += 1
        if not any(v and float(f"{v:.{digits}g}") == float(f"{x:.{digits}g}") for v in values):
            missing.append(m.group(0))
    assert quoted >= 3
    assert not missing, f"docs/network.md ({study}) quotes numbers not in its table: {missing}"
