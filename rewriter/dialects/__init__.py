"""Program dialects that live in their own package: one sub-package per language (``mavlink``)."""
