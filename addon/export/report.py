"""Export problems collected once per (object or material, problem).

The exporter never aborts for something it can approximate: it substitutes a
documented fallback and records one line here.  Fatal problems (no camera,
nothing to render, a degenerate camera) raise :class:`ExportError`.
"""
from __future__ import annotations


class ExportError(Exception):
    """A problem that makes the scene unrenderable (shown with ``report``/``error_set``)."""


class ExportReport:
    """Ordered, de-duplicated warnings: ``add("material 'Red'", "texture ignored")``."""

    def __init__(self):
        self._seen = set()
        self.warnings: list[str] = []

    def add(self, owner: str, message: str) -> None:
        key = (owner, message)
        if key not in self._seen:
            self._seen.add(key)
            self.warnings.append(f"{owner}: {message}")

    def __len__(self):
        return len(self.warnings)
