"""Parsing of the experiment commands' list arguments (user errors -> ValueError)."""
from __future__ import annotations

from ...base.labels import parse_sampler_text, split_sampler_list
from . import sources
from .sampler_spec import SamplerSpec

__all__ = ["SamplerSpec", "parse_int_list", "parse_pair", "parse_range_upper", "parse_sampler_spec",
           "parse_sampler_specs"]


def parse_int_list(text, *, flag, minimum=1):
    """Parse ``"1,2,4"``, ``"16..65536"`` (doubling) or ``"1..10:3"`` (step 3), or a mix.

    Returns a sorted list of distinct ints; raises ValueError naming ``flag``.
    """
    out = []
    text = str(text).strip()
    if not text:
        raise ValueError(f"{flag}: empty list")
    for item in text.split(","):
        item = item.strip()
        try:
            if ".." in item:
                lo_text, hi_text = item.split("..", 1)
                step = None
                if ":" in hi_text:
                    hi_text, step_text = hi_text.split(":", 1)
                    step = int(step_text)
                    if step < 1:
                        raise ValueError
                lo, hi = int(lo_text), int(hi_text)
                if hi < lo:
                    raise ValueError
                if step is None:
                    if lo < 1:
                        raise ValueError
                    v = lo
                    while v <= hi:
                        out.append(v)
                        v *= 2
                else:
                    out.extend(range(lo, hi + 1, step))
            else:
                out.append(int(item))
        except ValueError:
            raise ValueError(f"{flag}: cannot read {item!r} (use e.g. 1,2,4 or 16..65536 for doubling, "
                             "1..64:1 for a step)") from None
    bad = [v for v in out if v < minimum]
    if bad:
        raise ValueError(f"{flag}: values must be >= {minimum}, got {bad[0]}")
    return sorted(set(out))


def parse_pair(text, *, flag, names=None):
    """Parse ``"I,J"`` into two ints; entries may also be dimension names from ``names``."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 2 or not all(parts):
        raise ValueError(f"{flag}: expected two values I,J, got {text!r}")
    out = []
    for p in parts:
        try:
            out.append(int(p))
        except ValueError:
            if names is not None and p in names:
                out.append(list(names).index(p))
            else:
                hint = f"; dimension names: {', '.join(names)}" if names else ""
                raise ValueError(f"{flag}: {p!r} is not an integer{hint}") from None
    if any(v < 0 for v in out):
        raise ValueError(f"{flag}: values must be >= 0, got {text!r}")
    return out[0], out[1]


def parse_range_upper(text, *, flag):
    """Parse ``"0..D"`` (or just ``"D"``) into D (an int >= 1)."""
    t = str(text).strip()
    if ".." in t:
        lo, hi = t.split("..", 1)
        if lo.strip() not in ("", "0"):
            raise ValueError(f"{flag}: the pairs matrix starts at dimension 0, write 0..D (got {text!r})")
        t = hi
    try:
        d = int(t)
    except ValueError:
        raise ValueError(f"{flag}: expected 0..D with an integer D, got {text!r}") from None
    if d < 1:
        raise ValueError(f"{flag}: D must be >= 1 (at least dimensions 0 and 1), got {d}")
    return d


def parse_sampler_spec(text, *, flag="SAMPLER", randomize=None):
    """Parse one ``name[{key=value,...}][:randomize]`` into a validated :class:`SamplerSpec`.

    ``randomize`` (a ``--randomize`` flag) takes the place of the label's; the
    names, the option names and the combination are checked against the
    sampler library (its message lists the valid values).  ValueError naming
    ``flag`` for a malformed label.
    """
    try:
        name, options, rnd = parse_sampler_text(text)
    except ValueError as exc:
        raise ValueError(f"{flag}: {exc}") from None
    if not name:
        raise ValueError(f"{flag}: expected name[{{key=value,...}}][:randomize], got {text!r}")
    return sources.resolve(name, randomize or rnd, options)


def parse_sampler_specs(text, *, flag="--samplers"):
    """Parse ``"random,halton:owen,oa-bush{strength=3}:jitter"`` into validated :class:`SamplerSpec`s.

    Items are separated by commas outside braces (``a,b{x=1,y=2},c`` is three
    samplers).  The randomization defaults to the sampler's own default; names,
    option names and combinations are checked against the sampler library (its
    message lists the valid values).
    """
    specs = []
    try:
        items = split_sampler_list(text)
    except ValueError as exc:
        raise ValueError(f"{flag}: {exc}") from None
    for item in items:
        spec = parse_sampler_spec(item, flag=flag)
        if spec in specs:
            raise ValueError(f"{flag}: {spec.label} is listed twice")
        specs.append(spec)
    if not specs:
        raise ValueError(f"{flag}: no sampler given (e.g. random,halton:owen,sobol:owen)")
    return specs
