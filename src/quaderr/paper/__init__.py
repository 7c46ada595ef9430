"""The paper: its equations as printed and as corrected, its sweep-and-fit method, the audit.

Data flow: :mod:`~quaderr.paper.equations` (the registry of the paper's claims, each with its
printed and corrected form and its domain; the types in :mod:`~quaderr.paper.formula`) and
:mod:`~quaderr.paper.sweep` (sweep a parameter through the exact model or the paper's FFT) ->
:mod:`~quaderr.paper.fitting` (fit function families to a harmonic's course) ->
:mod:`~quaderr.paper.verification` (the computed verification table, against the references of
:mod:`~quaderr.paper.reference`, with the diagnosis of :mod:`~quaderr.paper.diagnosis`),
:mod:`~quaderr.paper.claims` (truncation limits, Fig. 7, the courses of the paper's method) and
:mod:`~quaderr.paper.figure_data` (the figures' data) -> :mod:`~quaderr.paper.audit` (all of it
at once).  :mod:`~quaderr.paper.report` and :mod:`~quaderr.paper.plots` present the audit; no
compute module imports them.

``quaderr.paper.equation("26").corrected(theta, params, n_terms)`` evaluates one claim.
"""

from quaderr.paper.equations import EQUATIONS, equation, equation_ids
from quaderr.paper.fitting import CourseFit, FamilyFit, fit_course
from quaderr.paper.formula import DomainError, PaperEquation, SeriesCoefficients
from quaderr.paper.sweep import SweepResult, sweep

__all__ = [
    "EQUATIONS",
    "CourseFit",
    "DomainError",
    "FamilyFit",
    "PaperEquation",
    "SeriesCoefficients",
    "SweepResult",
    "equation",
    "equation_ids",
    "fit_course",
    "sweep",
]
