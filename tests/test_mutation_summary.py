"""The mutation table (issue 7) matches the source, and the README quotes it as computed."""

from __future__ import annotations

import json
import re

import mutation_check as m


def test_every_mutation_matches_its_source_once() -> None:
    # A pattern that no longer matches (the code moved or changed) would leave its row unrun.
    for name, pattern, _, label, tried in m.MUTATIONS:
        text = (m.MODEL / name).read_text()
        found = len(re.findall(pattern, text, flags=re.M))
        assert found == 1, f"{name}: {label} ({tried}) matches {found} times"


def test_every_mutation_has_a_recorded_result() -> None:
    rows = json.loads((m.ROOT / "docs" / "mutation_rows.json").read_text())["rows"]
    recorded = {(r["constant"], r["tried"]): r["failed"] for r in rows}
    for *_, label, tried in m.MUTATIONS:
        assert (label, tried) in recorded, f"{label} ({tried}) never run"
        if recorded[(label, tried)] == "NOTHING FAILED":
            assert label in m.NOTES, f"{label} ({tried}) stays green without an analysis"


def test_readme_quotes_the_mutation_table() -> None:
    text = m.README.read_text()
    block = text.split(m.SUMMARY_BEGIN)[1].split(m.SUMMARY_END)[0]
    assert block.strip() == m.readme_summary(m.ROOT / "docs" / "mutation_rows.json")
    table = (m.ROOT / "docs" / "mutation_table.md").read_text()
    assert f"{len(m.MUTATIONS)} mutations, " in table


def test_summary_counts_green_and_missing_rows(tmp_path) -> None:  # type: ignore[no-untyped-def]
    first, second = m.MUTATIONS[0], m.MUTATIONS[1]
    rows = [{"constant": first[3], "tried": first[4], "failed": "NOTHING FAILED"},
            {"constant": second[3], "tried": second[4], "failed": "tests/x.py::t"}]
    path = tmp_path / "rows.json"
    path.write_text(json.dumps({"rows": rows, "runs": []}))
    text = m.readme_summary(path)
    assert f"Of the {len(m.MUTATIONS)} mutations" in text
    assert ", 1 make a test fail; 1 leaves every test green" in text
    assert f"{first[3]} ({first[4]})" in text
    assert f"; {len(m.MUTATIONS) - 2} were not run or no longer match the source." in text
