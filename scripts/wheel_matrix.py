"""The wheels the extension bundles: one table shared by the download and build scripts.

Blender lacks numba, llvmlite and OpenEXR; it ships numpy (never bundle it:
Blender's own numpy is first on ``sys.path`` and must win).  One numba version
serves both Python rows:

=================  ======  ======  =================================
Blender            Python  numpy   numba 0.68.1 / llvmlite 0.50.0
=================  ======  ======  =================================
4.2 LTS .. 5.0     3.11    1.26    supported (numpy >= 1.24)
5.1 .. 5.3         3.13    2.x     supported (numpy < 2.6)
=================  ======  ======  =================================

0.68.1 is also the version the development environment and CI use, so the
add-on runs the exact kernels the test suite checks.
"""
from __future__ import annotations

import re

PACKAGES = {"numba": "0.68.1", "llvmlite": "0.50.0", "OpenEXR": "3.5.3"}
PYTHONS = ("3.11", "3.13")

# Blender versions embedding each Python: (blender_version_min, blender_version_max or None).
# blender_version_max is exclusive (Blender's extension tool refuses version >= max).
# One zip per platform x Python carries exactly these bounds: Blender 4.2.0 picks
# wheels by platform only, so a zip with cp311 and cp313 wheels breaks it.
BLENDER_RANGES = {"3.11": ("4.2.0", "5.1.0"), "3.13": ("5.1.0", None)}


def python_tag(python: str) -> str:
    """"3.11" -> "cp311"."""
    return "cp" + python.replace(".", "")


def blender_range_text(python: str) -> str:
    """Human-readable Blender range of a Python row, e.g. "4.2.0 <= Blender < 5.1.0"."""
    lo, hi = BLENDER_RANGES[python]
    return f"{lo} <= Blender < {hi}" if hi else f"Blender >= {lo}"

# Blender platform id -> pip ``--platform`` tags to accept (newest first is not
# required; pip picks any compatible one).
PLATFORM_TAGS = {
    "linux-x64": ["manylinux_2_28_x86_64", "manylinux_2_27_x86_64", "manylinux_2_17_x86_64",
                  "manylinux2014_x86_64"],
    "windows-x64": ["win_amd64"],
    "macos-arm64": ["macosx_11_0_arm64", "macosx_12_0_arm64", "macosx_13_0_arm64",
                    "macosx_14_0_arm64"],
}

_WHEEL_RE = re.compile(r"^(?P<name>[^-]+)-(?P<version>[^-]+)(-\d[^-]*)?-(?P<py>[^-]+)-(?P<abi>[^-]+)-(?P<plat>[^-]+)\.whl$")


def parse_wheel(filename: str) -> dict:
    """Split a wheel filename into name, version, python tag, abi and platform tags."""
    m = _WHEEL_RE.match(filename)
    if not m:
        raise ValueError(f"not a wheel filename: {filename!r}")
    return m.groupdict()


def wheel_platform(filename: str) -> str:
    """Blender platform id ("linux-x64", ...) of a wheel, or "any" for pure wheels."""
    plat = parse_wheel(filename)["plat"]
    if plat == "any":
        return "any"
    for blender_id, tags in PLATFORM_TAGS.items():
        for tag in plat.split("."):
            if tag in tags or (blender_id == "linux-x64" and tag.startswith("manylinux") and tag.endswith("x86_64")) \
                    or (blender_id == "macos-arm64" and tag.startswith("macosx") and tag.endswith("arm64")):
                return blender_id
    raise ValueError(f"wheel {filename!r} is for none of the platforms {sorted(PLATFORM_TAGS)}")


def wheel_python(filename: str) -> str:
    """Python version ("3.11") a cpXY wheel is for."""
    py = parse_wheel(filename)["py"]
    m = re.fullmatch(r"cp(\d)(\d+)", py)
    if not m:
        raise ValueError(f"wheel {filename!r} is not a CPython-specific wheel")
    return f"{m.group(1)}.{m.group(2)}"
