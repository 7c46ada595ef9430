"""The import-linter contracts cover the package: no compute module escapes the rules."""

from __future__ import annotations

import pkgutil
import tomllib
from pathlib import Path

import quaderr

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"
PRESENTATION = {"plots", "report"}


def _contracts() -> dict[str, dict]:
    config = tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]
    assert config["root_package"] == "quaderr"
    assert config["include_external_packages"] is True
    return {c["id"]: c for c in config["contracts"]}


def _wing_modules() -> set[str]:
    """Every module of a wing (a sub-package of quaderr other than the CLI)."""
    out = set()
    for info in pkgutil.walk_packages(quaderr.__path__, "quaderr."):
        parts = info.name.split(".")
        if len(parts) >= 3 and parts[1] != "cli" and not info.ispkg:
            out.add(info.name)
    return out


def test_every_compute_module_is_bound_by_the_presentation_contract():
    contract = _contracts()["compute-not-presentation"]
    compute = {m for m in _wing_modules() if m.rsplit(".", 1)[1] not in PRESENTATION}
    # a new compute module must be added to the contract's source_modules (pyproject.toml)
    assert compute == set(contract["source_modules"])
    presentation = {m for m in _wing_modules() if m.rsplit(".", 1)[1] in PRESENTATION}
    assert presentation <= set(contract["forbidden_modules"])


def test_the_layers_name_every_wing_and_the_cli():
    wings = {name for _, name, ispkg in pkgutil.iter_modules(quaderr.__path__, "quaderr.")
             if ispkg}
    layered = set()
    for layer in _contracts()["layers"]["layers"]:
        layered |= {m.strip() for m in layer.replace(":", "|").split("|")}
    assert wings <= layered
