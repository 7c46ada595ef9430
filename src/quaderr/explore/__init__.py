"""The explorer: an interactive page for the exact error, served by ``quaderr explore``.

Data flow: :mod:`~quaderr.explore.state` (the page's state, its URL query, command line and
JSON) -> :mod:`~quaderr.explore.compute` (the work per change: error, spectrum, metrics,
winding class; the batched :mod:`~quaderr.explore.attribution`; the paper equation from
:mod:`~quaderr.explore.paper_match`) -> :mod:`~quaderr.explore.html` (the text views).
:mod:`~quaderr.explore.sources` turns the paper's cases, calibrations and recordings into
presets.  :mod:`~quaderr.explore.app` (with its Bokeh :mod:`~quaderr.explore.figures`)
builds the Panel page on top of them and :mod:`~quaderr.explore.server` serves it; only these
three import Panel or Bokeh (the ``explore`` extra), and this package imports none of them.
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
