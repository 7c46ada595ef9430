"""The explorer: an interactive page for the exact error, served by ``quaderr explore``.

Data flow: :mod:`~quaderr.explore.state` (the page's state, its URL query, command line and
JSON) -> :mod:`~quaderr.explore.compute` (the work per change: error, spectrum, metrics,
winding class, attribution, with :mod:`~quaderr.explore.paper_match` for the paper equation)
; :mod:`~quaderr.explore.sources` turns the paper's cases, calibrations and recordings into
presets.  :mod:`~quaderr.explore.app` builds the Panel page on top of them and
:mod:`~quaderr.explore.server` serves it; only those two import Panel (the ``explore`` extra).
"""

from quaderr.explore.compute import Snapshot, compute
from quaderr.explore.paper_match import PaperMatch, match_equation
from quaderr.explore.state import ExplorerState, Harmonic, parse_query, restore_query

__all__ = [
    "ExplorerState",
    "Harmonic",
    "PaperMatch",
    "Snapshot",
    "compute",
    "match_equation",
    "parse_query",
    "restore_query",
]
