"""Helpers below every other layer of ``crawler_env``: atomic file output (``io``) and
the bounds, estimates and progress bars of long runs (``budget``)."""
