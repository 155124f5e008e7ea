"""A sampler with its options and randomization, as the experiments pass it around.

Its own module so that both the argument parsing (:mod:`.specs`) and the door
to the sampler library (:mod:`.sources`) can use it without importing each other.
"""
from __future__ import annotations

from dataclasses import dataclass

from ...base.labels import canonical_options, format_options, parse_sampler_text, sampler_label


@dataclass(frozen=True)
class SamplerSpec:
    """A sampler with its randomization and options, as typed ``name[{k=v,...}][:randomize]``.

    ``options`` is the canonical tuple of (key, value) pairs, sorted by key
    (a dict or the text ``"k=v,..."`` given here is converted), so that equal
    configurations are equal and hashable.
    """

    sampler: str
    randomize: str
    options: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "options", canonical_options(self.options))

    @property
    def label(self):
        """``sampler{k=v,...}:randomize`` (no braces without options), keys sorted."""
        return sampler_label(self.sampler, self.randomize, self.options)

    @property
    def options_text(self):
        """The canonical ``"k=v,k2=v2"`` text of the options (``""`` for none): results.csv's ``options``."""
        return format_options(self.options)

    @property
    def options_dict(self):
        """The options as keyword arguments (``tracer.render(sampler_options=)``, ``points(**)``)."""
        return dict(self.options)

    @property
    def file_stem(self):
        """``sampler_randomize``, or ``sampler{k=v,...}_randomize`` with options: a study's per-spec file names."""
        text = self.options_text
        return f"{self.sampler}{'{' + text + '}' if text else ''}_{self.randomize}"

    @classmethod
    def from_label(cls, text):
        """The spec of a full label ``sampler[{options}]:randomize`` (e.g. a summary.json key); ValueError
        otherwise.  Syntax only: :func:`.specs.parse_sampler_spec` also checks the names."""
        name, options, randomize = parse_sampler_text(text)
        if not name or randomize is None:
            raise ValueError(f"expected a label sampler:randomize, got {text!r}")
        return cls(name, randomize, options)
