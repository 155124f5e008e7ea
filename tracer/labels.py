"""The one text form of a sampler with its randomization: ``sampler:randomize``.

The same form is typed (``--samplers halton:owen``, ``view sobol:owen``) and
printed (CLI lines, study/plot legends, summary.json keys, the Blender stats
line, viewer and panels), so a label read anywhere can be typed back.
Pure Python: imported by the add-on's UI code and the CLI without Numba.
"""
from __future__ import annotations

SEPARATOR = ":"


def sampler_label(sampler, randomize) -> str:
    """``"sobol:owen"`` for sampler ``sobol`` with ``owen`` randomization."""
    return f"{sampler}{SEPARATOR}{randomize}"


def split_sampler_label(text):
    """``"halton:owen"`` -> ``("halton", "owen")``; ``"halton"`` -> ``("halton", None)`` (the default)."""
    name, _, randomize = str(text).strip().partition(SEPARATOR)
    return name.strip(), (randomize.strip() or None)


def is_sampler_label(key) -> bool:
    """Whether a summary.json key is a sampler's entry (the others are e.g. ``"run"``)."""
    return isinstance(key, str) and SEPARATOR in key
