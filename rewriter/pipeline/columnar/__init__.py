"""The columnar lane: large G-code programs rewritten in chunks of arrays (issue 6).

:func:`rewrite_file` streams a program through :class:`~rewriter.pipeline.columnar.lane.Lane`
and gives the same output as :func:`rewriter.pipeline.rewrite.rewrite_text`, or raises
:class:`Declined` when the program needs what only the whole-file pipeline does.
"""

from rewriter.pipeline.columnar.shapes import Declined
from rewriter.pipeline.columnar.stream import rewrite_file

__all__ = ["Declined", "rewrite_file"]
