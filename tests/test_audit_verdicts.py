"""Every verdict of the paper audit pinned: all 20 claims, printed and corrected, with the class
of each diagnosis.

A change of a registry formula (a phase, a sign, a factor) changes a verdict or a diagnosis
class, and the table below goes red.  The classes are read off the diagnosis text by the
patterns in ``CLASSES``; the numbers in a phase diagnosis are part of the class (``+135 deg *
n`` is not ``+90 deg * n``).  A PASS must be exact: within 1e-10 deg of both references
(measured: at most 1.4e-12 deg, eq. (19)).
"""

from __future__ import annotations

import re

import pytest

from quaderr.paper.reference import PASS_DEG
from quaderr.paper.verification import EquationCheck, verify_paper

#: pattern -> class name ({0} is filled with the first group, if any).
CLASSES: tuple[tuple[str, str], ...] = (
    (r"sign of the series flipped", "sign flipped"),
    (r"phase off by ([+-]\d+) deg \* n", "phase off by {0} deg * n"),
    (r"phase is the constant ([+-]\d+) deg", "constant phase {0} deg"),
    (r"diverges at \d+ of \d+ sets", "diverges"),
    (r"amplitude holds only for (A1 = 1)", "amplitude holds only for {0}"),
    (r"phase mirrored", "phase mirrored"),
    (r"truncation only", "truncation"),
    (r"^offset by", "constant offset"),
    (r"^off by up to", "off pointwise"),
    (r"no pattern in the leading terms", "no pattern"),
)

#: eq_id -> (printed verdict, classes of the printed diagnosis, corrected verdict or None).
EXPECTED: dict[str, tuple[str, frozenset[str], str | None]] = {
    "8": ("PASS", frozenset(), None),
    "12": ("PASS", frozenset(), None),
    "13": ("PASS", frozenset(), None),
    "14": ("PASS", frozenset(), None),
    "18": ("FAIL", frozenset({"sign flipped", "phase off by +180 deg * n"}), "PASS"),
    "19": ("PASS", frozenset(), None),
    "20": ("FAIL", frozenset({"phase off by -90 deg * n"}), "PASS"),
    "21a": ("FAIL", frozenset({"phase off by +180 deg * n"}), "PASS"),
    "21b": ("PASS", frozenset(), None),
    "21c": ("PASS", frozenset(), None),
    "22a": ("PASS", frozenset(), None),
    "22b": ("PASS", frozenset(), None),
    "22c": ("PASS", frozenset(), None),
    "23a": ("FAIL", frozenset({"phase off by +135 deg * n"}), "PASS"),
    "23b": ("FAIL", frozenset({"phase off by +135 deg * n"}), "PASS"),
    "23c": ("FAIL", frozenset({"phase off by +135 deg * n"}), "PASS"),
    "24": ("FAIL", frozenset({"sign flipped", "phase off by +180 deg * n"}), "PASS"),
    "25": ("FAIL", frozenset({"constant phase +45 deg"}), "PASS"),
    "26": ("FAIL", frozenset({"diverges", "amplitude holds only for A1 = 1"}), "PASS"),
    "27": ("FAIL", frozenset({"diverges", "amplitude holds only for A1 = 1", "phase mirrored"}),
           "PASS"),
}

EXACT_DEG = 1e-10


def diagnosis_classes(text: str) -> frozenset[str]:
    """Classes found in a diagnosis; every ';'-separated finding must match one pattern."""
    found = set()
    for part in (p.strip() for p in text.split(";") if p.strip()):
        matched = False
        for pattern, name in CLASSES:
            for m in re.finditer(pattern, part):
                found.add(name.format(*m.groups()))
                matched = True
        assert matched, f"unclassified diagnosis finding: {part!r}"
    return frozenset(found)


@pytest.fixture(scope="module")
def audit() -> dict[str, EquationCheck]:
    return {check.eq_id: check for check in verify_paper()}


def test_the_audit_covers_exactly_the_20_claims(audit):
    assert list(audit) == list(EXPECTED)
    assert PASS_DEG == 1e-8  # the README: "PASS below 1e-8 deg"


@pytest.mark.parametrize("eq_id", list(EXPECTED))
def test_verdict_and_diagnosis_class(audit, eq_id):
    check = audit[eq_id]
    verdict, classes, corrected = EXPECTED[eq_id]
    assert check.verdict == verdict
    assert diagnosis_classes(check.printed.diagnosis) == classes
    if verdict == "PASS":
        assert check.printed.diagnosis == ""
        assert check.printed.max_deg < EXACT_DEG
    else:
        assert check.printed.max_deg > 1.0  # an erratum, not rounding
    assert check.corrected_verdict == corrected
    if check.corrected is not None:
        assert check.corrected.diagnosis == ""
        assert check.corrected.max_deg < EXACT_DEG


def test_classes_are_read_from_the_text():
    text = ("diverges at 1 of 36 sets (e.g. {'A1': 2.0}); amplitude holds only for A1 = 1 "
            "(series ratio differs); phase off by +135 deg * n")
    assert diagnosis_classes(text) == {"diverges", "amplitude holds only for A1 = 1",
                                       "phase off by +135 deg * n"}
    with pytest.raises(AssertionError, match="unclassified"):
        diagnosis_classes("something new")
