"""One program through the rewriter: track -> correct -> path (split, arcs) -> plan -> splice -> verify.

:func:`rewriter.pipeline.rewrite.rewrite_text` is the whole-file pipeline; :mod:`rewriter.pipeline.columnar`
streams large plain G-code programs in chunks of arrays; :mod:`rewriter.pipeline.report` turns outcomes into
what the user reads.
"""
