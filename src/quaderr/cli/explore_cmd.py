"""`quaderr explore`: serve the interactive explorer page (needs the ``explore`` extra)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Annotated

import typer

from quaderr.cli._app import CliError, app
from quaderr.cli._recording_opts import (
    ColumnsOption,
    PresetOption,
    ReferenceUnitOption,
    parse_columns,
)


@app.command("explore")
def explore(
    port: Annotated[
        int, typer.Option("--port", help="TCP port of the page; 0 picks a free one.")
    ] = 5006,
    no_browser: Annotated[
        bool, typer.Option("--no-browser", help="Do not open a web browser.")
    ] = False,
    calibration: Annotated[
        Path | None,
        typer.Option("--calibration", help="Offer the distortion of this calibration "
                                           "(JSON from `quaderr calibrate`) as a preset."),
    ] = None,
    recording: Annotated[
        list[Path] | None,
        typer.Option("--recording", help="Offer this recording's fitted distortion as a preset "
                                         "and draw its measured, fitted and corrected error "
                                         "(repeatable)."),
    ] = None,
    preset: PresetOption = None,
    columns: ColumnsOption = None,
    reference_unit: ReferenceUnitOption = None,
    address: Annotated[
        str, typer.Option("--address", help="Interface to listen on.")
    ] = "127.0.0.1",
) -> None:
    """Serve the explorer: sliders for every distortion, the exact error, spectrum and metrics.

    The page is at http://localhost:PORT/ (printed); a link restores the state. Ctrl-C stops it.
    """
    if calibration is not None and recording:
        raise CliError("give either --calibration or --recording, not both")
    if not 0 <= port <= 65535:
        raise CliError(f"--port must be in [0, 65535], got {port}")
    if importlib.util.find_spec("panel") is None or importlib.util.find_spec("bokeh") is None:
        raise CliError('quaderr explore needs Panel and Bokeh: pip install "quaderr[explore]"')
    if (preset or columns or reference_unit) and not recording:
        raise CliError("--preset, --columns and --reference-unit apply to --recording only")

    from quaderr.explore.app import ExplorerConfig  # Panel is imported only here
    from quaderr.explore.server import make_server, page_url, run
    from quaderr.explore.sources import calibration_preset, paper_presets, recording_preset

    presets = list(paper_presets())
    overlays = {}
    initial = None
    if calibration is not None:
        item = calibration_preset(calibration, key="calibration")
        presets.append(item)
        initial = item.key
    for index, path in enumerate(recording or [], start=1):
        if not path.is_file():
            raise CliError(f"--recording {str(path)!r} does not exist or is not a file")
        item, overlay = recording_preset(path, key=f"recording-{index}", preset=preset,
                                         columns=parse_columns(columns),
                                         reference_unit=reference_unit)
        presets.append(item)
        if overlay is not None:
            overlays[item.key] = overlay
        initial = initial or item.key
    config = ExplorerConfig(presets=tuple(presets), overlays=overlays, initial=initial)
    server = make_server(config, port=port, address=address)
    print(f"quaderr explorer at {page_url(server.port)}  (Ctrl-C stops it)", flush=True)
    sys.stdout.flush()
    run(server, open_browser=not no_browser)
