"""Image snapshots: a hash of every image of a fixed list of small renders.

Made for moves that must not change a single pixel (issue 27's package layout):
run it before the change, keep the JSON, run it after and compare::

    python scripts/image_snapshots.py --out /tmp/snapshots-before.json
    python scripts/image_snapshots.py --out /tmp/snapshots-after.json --compare /tmp/snapshots-before.json

Each case is one :func:`tracer.render` call; its entry is the sha256 of the
float32 image bytes (or, for a case the library refuses, ``"error: <message>"``,
which must stay the same too).  The cases: every sampler with up to two of its
randomizations (its default and the first other one) on the Cornell box; path
and next-event estimation; the bundled scenes of ``sample_scenes/``; a thin lens,
a shutter and both; the global mapping; and ``points()`` of every sampler.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import tracer  # noqa: E402

SIZE = 16          # film side of every case (pixels)
SPP = 16           # samples per pixel (a power of two and a square: every set accepts it)


def _digest(array) -> str:
    return hashlib.sha256(np.ascontiguousarray(array, dtype=np.float32).tobytes()).hexdigest()


def _case(fn):
    try:
        return _digest(fn())
    except (ValueError, OSError) as e:
        return f"error: {type(e).__name__}: {e}"


def _small(scene, size=SIZE):
    cam = dataclasses.replace(scene.camera, width=size, height=size)
    return dataclasses.replace(scene, camera=cam)


def _camera(scene, **fields):
    return dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, **fields))


def cases():
    """{case name: function returning an image (or a point array)}."""
    box = tracer.cornell_box(SIZE, SIZE)
    out = {}
    for info in tracer.samplers():
        name = info["name"]
        rands = [info["default_randomization"]] + [r for r in info["randomizations"]
                                                   if r != info["default_randomization"]][:1]
        for rand in rands:
            for integrator in ("path", "nee"):
                out[f"render/{name}:{rand}/{integrator}"] = (
                    lambda n=name, r=rand, i=integrator: tracer.render(
                        box, sampler=n, randomize=r, spp=SPP, seed=3, integrator=i, threads=1).image)
            out[f"points/{name}:{rand}"] = (
                lambda n=name, r=rand: tracer.points(n, 64, 6, seed=5, randomize=r))
        if "global" in info["mappings"]:
            out[f"render/{name}/global"] = (lambda n=name: tracer.render(
                box, sampler=n, spp=SPP, seed=1, mapping="global", threads=1).image)
    for path in sorted((ROOT / "sample_scenes").glob("*.json")):
        scene = _small(tracer.load_scene(path))
        for integrator in ("path", "nee"):
            out[f"scene/{path.stem}/{integrator}"] = (lambda s=scene, i=integrator: tracer.render(
                s, sampler="sobol", spp=SPP, seed=2, integrator=i, threads=1).image)
    camera_cases = {"lens": dict(aperture_radius=0.05), "shutter": dict(shutter=(0.0, 1.0)),
                    "lens+shutter": dict(aperture_radius=0.05, shutter=(0.0, 1.0))}
    for label, fields in camera_cases.items():
        scene = _camera(box, **fields)
        for sampler in ("sobol", "pmj02", "random"):
            out[f"camera/{label}/{sampler}"] = (lambda s=scene, n=sampler: tracer.render(
                s, sampler=n, spp=SPP, seed=4, integrator="nee", threads=1).image)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="JSON file of {case: sha256}")
    ap.add_argument("--compare", help="an earlier JSON: every case must have the same hash")
    args = ap.parse_args(argv)
    hashes = {}
    for name, fn in cases().items():
        hashes[name] = _case(fn)
        print(f"{name}: {hashes[name][:16]}", flush=True)
    pathlib.Path(args.out).write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
    errors = sum(v.startswith("error") for v in hashes.values())
    print(f"{len(hashes)} cases ({errors} refused by the library), written to {args.out}")
    if args.compare:
        before = json.loads(pathlib.Path(args.compare).read_text())
        missing = sorted(set(before) - set(hashes))
        new = sorted(set(hashes) - set(before))
        changed = sorted(k for k in set(before) & set(hashes) if before[k] != hashes[k])
        for k in missing:
            print(f"missing now: {k}")
        for k in new:
            print(f"new (a sampler or case added since): {k}")
        for k in changed:
            print(f"changed: {k}")
        same = len(set(before) & set(hashes)) - len(changed)
        print(f"{same} of {len(before)} cases identical, {len(new)} new")
        return 1 if missing or changed else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
