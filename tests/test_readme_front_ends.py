"""Every command line of the README's "Real front ends" section runs as written.

The files it names (scope.csv, pairs.csv, ...) are made here, shaped as the text describes
them (an 8-bit capture around mid-supply, two differential pairs, a 32-period ring, a
resolver at 200 kHz, a spinning motor, a homodyne interferometer); each code block runs in
a folder of its own, its lines in order, and every line must exit 0.
"""

from __future__ import annotations

import math
import re
import shlex
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion
from quaderr.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _section() -> str:
    text = README.read_text()
    start = text.index("## Real front ends")
    end = text.index("\n## ", start + 3)
    return text[start:end]


def _blocks() -> list[list[str]]:
    blocks = re.findall(r"```bash\n(.*?)```", _section(), flags=re.S)
    return [[line for line in block.splitlines() if line.startswith("quaderr ")]
            for block in blocks]


def _write(path: Path, header: str, columns: list[np.ndarray]) -> None:
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="",
               fmt="%.17g")


def _scope(path: Path) -> None:  # the capture: 8-bit, around 2.4 V, 9 deg quadrature
    rng = np.random.default_rng(1)
    theta = np.sort(rng.uniform(-math.pi, math.pi, 3000))
    s, c = Distortion(cos_amplitude=1.1, sin_amplitude=1.1,
                      sin_phase=math.radians(9.0)).signals(theta)
    step = 5.0 / 256
    adc = [np.round((2.4 + x + 0.3 * step * rng.standard_normal(x.size)) / step) * step
           for x in (s, c)]
    _write(path, "ch1,ch2,enc", [adc[0], adc[1], theta / (2 * math.pi)])


def _pairs(path: Path) -> None:
    rng = np.random.default_rng(2)
    theta = rng.uniform(0, 2 * math.pi, 2000)
    s, c = Distortion(sin_amplitude=0.97, sin_phase=0.02).signals(theta)
    cm = 2.5 + 0.01 * np.cos(2 * theta)
    noise = [1e-3 * rng.standard_normal(theta.size) for _ in range(4)]
    _write(path, "a,b,c,d,ref", [cm + s / 2 + noise[0], cm - s / 2 + noise[1],
                                 2.5 + c / 2 + noise[2], 2.5 - c / 2 + noise[3],
                                 theta / (2 * math.pi)])


def _ring(path: Path) -> None:
    rng = np.random.default_rng(3)
    m = np.sort(rng.uniform(0, 2 * math.pi, 8000))
    s, c = Distortion(cos_offset=0.02, sin_phase=0.01).signals(32 * (m + 5e-4 * np.sin(m)))
    _write(path, "sin,cos,reference", [s + 1e-3 * rng.standard_normal(m.size), c,
                                       m / (2 * math.pi)])


def _resolver(path: Path) -> None:
    rate, carrier = 200_000.0, 10_000.0
    t = np.arange(12_000) / rate
    theta = 2 * math.pi * 20 * t
    wave = np.cos(2 * math.pi * carrier * t + 0.3)
    _write(path, "s1,s2,r1", [1.02 * np.sin(theta) * wave, np.cos(theta) * wave,
                              np.cos(2 * math.pi * carrier * t)])


def _spin(path: Path) -> None:
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 3.0, 4000)
    theta = 2 * math.pi * t + 0.02 * t**2
    s, c = Distortion(sin_amplitude=0.98, cos_harmonics={3: (0.01, 0.4)}).signals(theta)
    _write(path, "a,b,t", [s + 2e-4 * rng.standard_normal(t.size), c, t])


def _homodyne(path: Path) -> None:
    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 1.0, 6000)
    phase = 2 * math.pi * 150 * t
    _write(path, "ch1,ch2,t", [np.sin(phase) + 0.05 * t + 1e-3 * rng.standard_normal(t.size),
                               np.cos(phase + 0.05), t])


def _ring_signals(path: Path) -> None:  # the same ring without its reference column
    _ring(path)
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    _write(path, "sin,cos", [table[:, 0], table[:, 1]])


def _run(path: Path) -> None:  # a long run against an encoder: offset and gain drift
    rng = np.random.default_rng(6)
    t = np.linspace(0.0, 100.0, 20_000)
    theta = 2 * math.pi * t
    cos = 0.01 + 0.02 * t / 100 + (1 + 0.03 * t / 100) * np.cos(theta)
    _write(path, "a,b,enc,t", [np.sin(theta + 0.01) + 1e-3 * rng.standard_normal(t.size),
                               cos + 1e-3 * rng.standard_normal(t.size), t, t])


MAKERS: dict[str, Callable[[Path], None]] = {
    "scope.csv": _scope, "pairs.csv": _pairs, "ring.csv": _ring, "resolver.csv": _resolver,
    "spin.csv": _spin, "homodyne.csv": _homodyne, "ring-signals.csv": _ring_signals,
    "run.csv": _run,
}


def test_the_section_has_a_command_line_per_front_end():
    lines = [line for block in _blocks() for line in block]
    for option in ("--no-centre", "--columns sin_p=", "--periods-per-turn", "demodulate",
                   "--time-reference", "--window", "--wavelength"):
        assert any(option in line for line in lines), option
    assert len(_blocks()) >= 7  # bias, ADC, pairs, periods, resolver, time, drift


@pytest.mark.parametrize("index", range(len(_blocks())))
def test_readme_block_runs(index, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COLUMNS", "200")
    monkeypatch.chdir(tmp_path)
    for line in _blocks()[index]:
        args = shlex.split(line, comments=True)[1:]
        for name in {a for a in args if a.endswith(".csv")}:
            if not Path(name).exists() and name in MAKERS:
                MAKERS[name](Path(name))
        inputs = [a for a in args[1:2] if a.endswith(".csv")]
        for name in inputs:
            assert Path(name).exists(), f"the README names {name}, which no maker writes"
        code = main(args)
        captured = capsys.readouterr()
        assert code == 0, f"{line!r} exited {code}: {captured.err}"
