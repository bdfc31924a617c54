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
