"""The one text form of a sampler with its options and randomization:
``sampler{key=value,...}:randomize``.

The same form is typed (``--samplers halton:owen,oa-bush{strength=3}:jitter``,
``view sobol:owen``, ``render --sampler faure-sequence{base=7}``,
``tracer.points("oa-bush{strength=3}", ...)``) and printed (CLI lines,
study/plot legends, summary.json keys, EXR headers, the Blender stats line,
viewer and panels), so a label read anywhere can be typed back.  The options
part is optional, and so is ``:randomize`` where a default is meant
(``halton``, ``halton:owen`` and ``oa-bush{strength=3}`` are all valid).

Canonical form (what :func:`sampler_label` writes): option keys sorted, values
written by :func:`format_value` (``3``, ``0.5``, ``true``, ``fibonacci``) and
read back by :func:`parse_value` (an integer, a float, a bool, else the string),
no braces when there are no options.  Option values may not contain the
characters of the syntax itself (``{ } , = :``) or spaces.

Pure Python: imported by the add-on's UI code and the CLI without Numba.
Which option names a sampler accepts is the catalogue's business
(:func:`tracer.sampling.catalogue.check_option_names`).
"""
from __future__ import annotations

import math
import re

SEPARATOR = ":"
OPEN, CLOSE = "{", "}"
_RESERVED = set("{},=:") | {" ", "\t", "\n"}
_INT = re.compile(r"[+-]?\d+\Z")
_FLOAT = re.compile(r"[+-]?(\d+\.\d*|\.\d+|\d+)([eE][+-]?\d+)?\Z")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


# ----------------------------------------------------------------- option values
def parse_value(text):
    """``"3"`` -> 3, ``"0.5"`` -> 0.5, ``"true"``/``"false"`` -> bool, anything else: the string."""
    t = str(text).strip()
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    if _INT.match(t):
        return int(t)
    if _FLOAT.match(t):
        return float(t)
    return t


def format_value(value, key="option"):
    """The text of an option value that :func:`parse_value` reads back as the same value.

    Raises
    ------
    ValueError
        A value the text form cannot hold (a list, NaN, a string with ``{},=:``
        or spaces), naming ``key``.
    """
    if hasattr(value, "item") and callable(value.item) and not isinstance(value, (str, bytes)):
        value = value.item()                      # numpy scalars
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"option {key}: {value!r} cannot be written in a sampler label")
        return repr(value)
    if isinstance(value, str):
        text = value.strip()
        if not text or any(c in _RESERVED for c in text):
            raise ValueError(f"option {key}: value {value!r} cannot be written in a sampler label "
                             "(no spaces or any of { } , = :)")
        return text
    raise ValueError(f"option {key}: value {value!r} cannot be written in a sampler label "
                     "(numbers, true/false and words only)")


def canonical_options(options) -> tuple:
    """``options`` (a dict, a sequence of (key, value) pairs, or the text ``"k=v,..."``)
    as the canonical tuple of (key, value) pairs sorted by key, each value as the
    text form reads it back (``{"strength": "3"}`` -> ``(("strength", 3),)``)."""
    if options is None:
        return ()
    if isinstance(options, str):
        return parse_options(options)
    pairs = options.items() if isinstance(options, dict) else options
    out = {}
    for pair in pairs:
        try:
            key, value = pair
        except (TypeError, ValueError):
            raise ValueError(f"sampler options: expected (key, value) pairs, got {pair!r}") from None
        key = _check_key(key, options)
        if key in out:
            raise ValueError(f"sampler options: {key} is given twice")
        out[key] = parse_value(format_value(value, key))
    return tuple(sorted(out.items()))


def format_options(options) -> str:
    """The canonical text ``"k=v,k2=v2"`` of ``options`` (keys sorted; ``""`` for none)."""
    return ",".join(f"{k}={format_value(v, k)}" for k, v in canonical_options(options))


def parse_options(text) -> tuple:
    """``"strength=3"`` -> ``(("strength", 3),)``: the canonical tuple (keys sorted); ValueError
    for an item without ``=``, an empty key or value, a key given twice."""
    out = {}
    text = str(text).strip()
    if not text:
        return ()
    for item in text.split(","):
        key, eq, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not eq or not value:
            raise ValueError(f"sampler options {text!r}: expected key=value, got {item.strip()!r}")
        key = _check_key(key, text)
        if key in out:
            raise ValueError(f"sampler options {text!r}: {key} is given twice")
        if any(c in _RESERVED for c in value):
            raise ValueError(f"sampler options {text!r}: the value of {key} cannot hold spaces or any of {{ }} , = :")
        out[key] = parse_value(value)
    return tuple(sorted(out.items()))


def _check_key(key, where):
    if not isinstance(key, str) or not _KEY.match(key):
        raise ValueError(f"sampler options {where!r}: {key!r} is not an option name (letters, digits, _)")
    return key


# ----------------------------------------------------------------------- labels
def sampler_label(sampler, randomize, options=()) -> str:
    """``"sobol:owen"``; with options ``"oa-bush{strength=3}:jitter"`` (keys sorted)."""
    text = format_options(options)
    return f"{sampler}{OPEN + text + CLOSE if text else ''}{SEPARATOR}{randomize}"


def parse_sampler_text(text):
    """``"oa-bush{strength=3}:jitter"`` -> ``("oa-bush", (("strength", 3),), "jitter")``.

    The options part and ``:randomize`` are optional: ``"halton"`` ->
    ``("halton", (), None)`` (None: the sampler's default randomization).
    Syntax only (names are checked by the sampler catalogue); ValueError for
    unbalanced or misplaced braces and malformed options, naming the text.
    """
    raw = str(text)
    t = raw.strip()
    head, options = t, ()
    if OPEN in t or CLOSE in t:
        i = t.find(OPEN)
        j = t.find(CLOSE)
        if i < 0 or j < i or t.count(OPEN) != 1 or t.count(CLOSE) != 1:
            raise ValueError(f"sampler {raw!r}: expected name{{key=value,...}}[:randomize] "
                             "with one pair of braces")
        rest = t[j + 1:].strip()
        if rest and not rest.startswith(SEPARATOR):
            raise ValueError(f"sampler {raw!r}: after the options '}}' only ':randomize' may follow, got {rest!r}")
        if SEPARATOR in t[:i]:
            raise ValueError(f"sampler {raw!r}: the options {{...}} go right after the sampler's name "
                             "(name{key=value}:randomize)")
        options = parse_options(t[i + 1:j])
        head = t[:i] + rest
    name, _, randomize = head.partition(SEPARATOR)
    name, randomize = name.strip(), randomize.strip()
    if SEPARATOR in randomize:
        raise ValueError(f"sampler {raw!r}: expected name[{{options}}][:randomize], one ':'")
    return name, options, (randomize or None)


def split_sampler_label(text):
    """``"halton:owen"`` -> ``("halton", "owen")``; ``"halton"`` -> ``("halton", None)`` (the default).

    For labels without options; :func:`parse_sampler_text` reads every label
    (a label with options is refused here rather than have them dropped).
    """
    name, options, randomize = parse_sampler_text(text)
    if options:
        raise ValueError(f"sampler {text!r} has options: read it with parse_sampler_text")
    return name, randomize


def split_sampler_list(text):
    """``"a,b{x=1,y=2}:owen,c"`` -> ``["a", "b{x=1,y=2}:owen", "c"]``: commas inside braces do not split
    (items stripped, empty ones dropped); ValueError for unbalanced braces."""
    items, depth, cur = [], 0, []
    for c in str(text):
        if c == OPEN:
            depth += 1
        elif c == CLOSE:
            depth -= 1
            if depth < 0:
                raise ValueError(f"sampler list {text!r}: '}}' without '{{'")
        if c == "," and depth == 0:
            items.append("".join(cur))
            cur = []
        else:
            cur.append(c)
    if depth:
        raise ValueError(f"sampler list {text!r}: '{{' without '}}'")
    items.append("".join(cur))
    return [s.strip() for s in items if s.strip()]


def is_sampler_label(key) -> bool:
    """Whether a summary.json key is a sampler's entry (the others are e.g. ``"run"``)."""
    return isinstance(key, str) and SEPARATOR in key
