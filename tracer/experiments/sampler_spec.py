"""A sampler with its randomization, as the experiments pass it around.

Its own module so that both the argument parsing (:mod:`.specs`) and the door
to the sampler library (:mod:`.sources`) can use it without importing each other.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..labels import sampler_label, split_sampler_label


@dataclass(frozen=True)
class SamplerSpec:
    """A sampler with its randomization, as typed ``name[:randomize]``."""

    sampler: str
    randomize: str

    @property
    def label(self):
        return sampler_label(self.sampler, self.randomize)

    @classmethod
    def from_label(cls, text):
        """The spec of a full label ``sampler:randomize`` (e.g. a summary.json key); ValueError otherwise."""
        name, randomize = split_sampler_label(text)
        if not name or randomize is None:
            raise ValueError(f"expected a label sampler:randomize, got {text!r}")
        return cls(name, randomize)
