"""A sampler as the Python API receives it: a name or a label, plus keyword arguments.

``tracer.render(scene, sampler="oa-bush{strength=3}:jitter")``,
``tracer.points("faure-sequence{base=7}", n, dims)`` and
``tracer.sampling.make_context`` take the text form of :mod:`tracer.base.labels`
as well as a plain name; :func:`read_sampler` is the one place that splits it
and merges it with the explicit ``randomize=`` and keyword options.  Pure
Python (no Numba): the catalogue knows the option names.
"""
from __future__ import annotations

from ..base.labels import canonical_options, format_options, parse_sampler_text, sampler_label
from . import catalogue


def read_sampler(sampler, randomize=None, options=None):
    """``(name, randomize, options)`` of ``sampler`` given as ``name{k=v,...}:randomize`` or a name.

    Parameters
    ----------
    sampler : str
        A sampler name or label (the options part and ``:randomize`` optional).
    randomize : str or None
        The explicit randomization (None: the label's, else the sampler's default).
    options : dict or None
        Explicit keyword options; the label's options are added to a copy.

    Returns
    -------
    name : str
    randomize : str or None
    options : dict
        The explicit options with the label's (values as parsed: ``3`` an int).

    Raises
    ------
    ValueError
        Malformed label; an option the sampler does not have (naming the valid
        ones); the same randomization or option given in the label and as a
        keyword with different values (naming both).
    """
    merged = dict(options or {})
    if not isinstance(sampler, str):
        return sampler, randomize, merged               # make_context names the bad value
    name, text_options, text_randomize = parse_sampler_text(sampler)
    if not (text_options or text_randomize) and name == sampler:
        return sampler, randomize, merged
    if text_options:
        catalogue.check_option_names(name, text_options)
    if text_randomize is not None:
        if randomize is not None and randomize != text_randomize:
            raise ValueError(f"sampler {sampler!r} names the randomization {text_randomize!r} and "
                             f"randomize={randomize!r} another: give it once")
        randomize = text_randomize
    for key, value in text_options:
        if key in merged and canonical_options({key: merged[key]}) != ((key, value),):
            raise ValueError(f"sampler {sampler!r} gives {key}={format_options({key: value})[len(key) + 1:]} "
                             f"and the keyword option {key}={merged[key]!r}: give it once")
        merged[key] = value
    return name, randomize, merged


def own_options(name, options) -> tuple:
    """The canonical (key, value) pairs of ``options`` that are sampler ``name``'s own (its
    catalogue entry's ``options``): what its label carries and outputs record.  Generic
    options (``decorrelate``, ``random_dims``, ``pixel``, ...) are left out."""
    valid = set(catalogue.get_entry(name).options)
    return canonical_options({k: v for k, v in (options or {}).items() if k in valid})


def canonical_label(sampler, randomize=None, options=None) -> str:
    """The canonical label of a sampler given as the API takes it, the default randomization
    filled in: ``("oa-bush{strength=3}", None)`` -> ``"oa-bush{strength=3}:correlated-multi-jitter"``
    (formatting only: ``points``/``make_context`` validate the randomization)."""
    name, randomize, options = read_sampler(sampler, randomize, options)
    if randomize is None:
        randomize = catalogue.get_entry(name).default
    return sampler_label(name, randomize, own_options(name, options))
