"""The public API is pinned: quaderr.__all__ and each wing's __all__, exactly, and all resolve."""

from __future__ import annotations

import importlib
import inspect

import pytest

import quaderr

#: Exactly the names quaderr exported before the wings (commit b77947a), plus InputError (the
#: validation error, issue 7) and the warning classes a caller filters on; no more, no fewer.
QUADERR = {
    "Attribution", "Calibration", "Contribution", "CorrectionAssessment", "CourseFit",
    "Distortion", "EllipseFit", "ErrorFit", "ErrorMetrics", "FamilyFit", "HarmonicFit",
    "IllConditionedWarning", "InputError", "JumpUncertaintyWarning", "ParsevalRoundingWarning",
    "PartialArcWarning", "PeakUncertaintyWarning",
    "QuaderrWarning", "Recording", "Spectrum", "SweepResult", "__version__",
    "angle_error", "attribute", "error_metrics", "error_spectrum", "exact_error", "export_c",
    "fit_course", "fit_ellipse", "fit_ellipse_chunks", "fit_error", "fit_harmonic",
    "fit_harmonic_chunks", "paper", "read_recording", "spectrum_of", "sweep", "theory", "wrap",
}
WINGS = {
    "quaderr.budget": {
        "METRICS", "QUANTILE_LEVELS", "WORST_CASE_CONVENTION", "Allowed", "Budget",
        "BudgetSpec", "FirstOrder", "MonteCarlo", "Quantity", "Sensitivity", "Tolerance",
        "WorstCase", "allowed_alone", "allowed_scale", "allowed_tolerances", "first_order",
        "first_order_error", "first_order_indices", "load_spec", "metric_of", "metric_values",
        "monte_carlo", "parse_spec", "quantile_interval", "run_budget", "sensitivities",
        "wilson_interval", "worst_case",
    },
    "quaderr.explore": {
        "ExplorerState", "Harmonic", "PaperMatch", "Snapshot", "compute", "match_equation",
        "parse_query", "restore_query",
    },
    "quaderr.fleet": {
        "FleetError", "FleetProgress", "Limit", "Limits", "UnitOptions", "clopper_pearson",
        "error_figures", "expand_inputs", "load_limits", "parse_limits", "process_unit",
        "read_table", "run", "simulate_recordings", "simulate_spec", "summarize",
        "summary_json", "valid_names",
    },
    "quaderr.model": {
        "Distortion", "ErrorMetrics", "Spectrum", "angle_error", "error_metrics",
        "error_spectrum", "exact_error", "spectrum_of", "theory", "wrap",
    },
    "quaderr.paper": {
        "CourseFit", "DomainError", "EQUATIONS", "FamilyFit", "PaperEquation",
        "SeriesCoefficients", "SweepResult", "equation", "equation_ids", "fit_course", "sweep",
    },
    "quaderr.sensor": {
        "Attribution", "Calibration", "Contribution", "CorrectionAssessment", "CrossValidation",
        "EllipseFit", "ErrorFit", "HarmonicFit", "Recording", "RecordingError", "attribute",
        "cross_validate", "export_c",
        "fit_ellipse", "fit_ellipse_chunks", "fit_error", "fit_harmonic", "fit_harmonic_chunks",
        "iter_recording", "read_recording",
        # the front ends (issue 13)
        "BiasDetection", "Demodulation", "DifferentialSignals", "PeriodsAnalysis",
        "Quantisation", "TimeReferenceFit", "WindowFits", "analyze_periods", "demodulate",
        "bias_of_fit", "detect_bias", "detect_quantisation", "differential", "displacement",
        "fit_time_reference", "fit_windows", "read_differential", "remove_bias",
        "shift_calibration",
        # calibration kinds of many periods per turn and of drifting parameters (issue 13)
        "PeriodicCalibration", "WindowedCalibration", "load_calibration",
    },
}


def test_quaderr_all_is_pinned():
    assert len(quaderr.__all__) == len(set(quaderr.__all__))  # no duplicates
    assert set(quaderr.__all__) == QUADERR


@pytest.mark.parametrize("wing", sorted(WINGS))
def test_wing_all_is_pinned(wing):
    module = importlib.import_module(wing)
    assert len(module.__all__) == len(set(module.__all__))
    assert set(module.__all__) == WINGS[wing]


@pytest.mark.parametrize("module_name", ["quaderr", *sorted(WINGS)])
def test_every_exported_name_resolves(module_name):
    module = importlib.import_module(module_name)
    for name in module.__all__:
        assert getattr(module, name) is not None, f"{module_name}.{name}"
    # `from module import *` gives exactly __all__ (a misspelt entry raises here)
    namespace: dict[str, object] = {}
    exec(f"from {module_name} import *", namespace)
    assert set(namespace) - {"__builtins__"} == set(module.__all__)


def test_top_level_names_are_the_wings_objects():
    # quaderr re-exports the wings' objects, not copies or shims
    for wing in WINGS:
        module = importlib.import_module(wing)
        for name in set(module.__all__) & QUADERR:
            assert getattr(quaderr, name) is getattr(module, name), name


def test_paper_equation_lookup_keeps_working():
    entry = quaderr.paper.equation("26")
    assert entry.id == "26"
    assert quaderr.paper.equation("(26)") is entry


def test_no_shim_of_the_old_modules():
    for old in ("quaderr.sensor.estimate", "quaderr.estimate", "quaderr.correct", "quaderr.io"):
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(old)


def test_public_functions_take_options_by_keyword():
    # options after the data arguments are keyword-only (docs/architecture.md, "Names")
    checks = {
        quaderr.Calibration.fit: {"model", "harmonics", "table_tolerance", "table_size"},
        quaderr.Calibration.fit_chunks: {"model", "harmonics", "table_tolerance", "table_size",
                                         "source"},
        quaderr.fit_harmonic: {"harmonics", "max_harmonics"},
        quaderr.fit_error: {"harmonics", "max_harmonics"},
        quaderr.fit_ellipse: {"max_iterations", "foot_steps", "bias_correction"},
        quaderr.sweep: {"n_harmonics", "method", "n_samples"},
        quaderr.fit_course: {"families", "exact_tolerance"},
        quaderr.attribute: {"n_samples", "n_harmonics", "remove_mean"},
    }
    for func, options in checks.items():
        parameters = inspect.signature(func).parameters
        for name in options:
            assert parameters[name].kind is inspect.Parameter.KEYWORD_ONLY, (func, name)
