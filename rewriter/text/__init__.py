"""Program text as bytes: reading and atomic writing, literal styles, splicing edits, documented limits.

Nothing here knows a dialect's meaning or a robot: it is the lossless layer every dialect reads from and
every rewrite is written through.
"""
