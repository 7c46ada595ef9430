"""The complete computed audit of the paper: the equations, the numerical claims, the method.

:func:`audit_paper` runs :func:`~quaderr.paper.verification.verify_paper` and the claims of
:mod:`~quaderr.paper.claims`; :data:`AUDIT_STEPS` is the number of progress steps it reports.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from quaderr.paper.claims import (
    CourseCheck,
    SSEClaim,
    TruncationStudy,
    course_checks,
    course_specs,
    fig7_claim,
    sse_claims,
    truncation_studies,
)
from quaderr.paper.equations import EQUATIONS
from quaderr.paper.verification import EquationCheck, verify_paper

__all__ = [
    "AUDIT_STEPS",
    "PaperAudit",
    "audit_paper",
]

# ================================================================= everything at once
@dataclass(frozen=True)
class PaperAudit:
    """The complete computed audit: equations, numerical claims and the paper's method."""

    checks: tuple[EquationCheck, ...]
    truncation: tuple[TruncationStudy, ...]
    fig7_max_deg: float
    fig7_amplitude_deg: float
    courses: tuple[CourseCheck, ...]
    sse: tuple[SSEClaim, ...]
    n_terms: int | None


def audit_paper(
    *, n_terms: int | None = None, progress: Callable[[str], None] | None = None
) -> PaperAudit:
    """Run :func:`verify_paper`, the truncation study, the Fig. 7 claim and the course fits."""
    checks = verify_paper(n_terms=n_terms, progress=progress)
    truncation = truncation_studies()
    if progress is not None:
        progress("truncation")
    fig7 = fig7_claim()
    courses = course_checks(progress=progress)
    return PaperAudit(
        checks=checks,
        truncation=truncation,
        fig7_max_deg=fig7[0],
        fig7_amplitude_deg=fig7[1],
        courses=courses,
        sse=sse_claims(courses),
        n_terms=n_terms,
    )


#: Number of progress steps of :func:`audit_paper`.
AUDIT_STEPS = len(EQUATIONS) + 1 + len(course_specs())
