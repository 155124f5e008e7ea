"""`python -m tracer render` and `python -m tracer bench`."""
from __future__ import annotations

import sys
import time


def register(sub):
    p = sub.add_parser("render", help="render a scene file (default: the bundled Cornell box)",
                       description="Render SCENE (a scene .json; default: the bundled Cornell box) to an EXR.")
    p.add_argument("scene", nargs="?", help="scene file (.json); omitted: the bundled Cornell box")
    p.add_argument("-o", "--output", required=True, help="output EXR path")
    p.add_argument("--sampler", default=None, help="sampler name (default: the scene's, else sobol)")
    p.add_argument("--randomize", default=None, help="randomization (default: the sampler's default)")
    p.add_argument("--mapping", default=None, choices=["per-pixel", "global"])
    p.add_argument("--spp", type=int, default=None, help="samples per pixel (default: the scene's, else 16)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--integrator", default=None, choices=["path", "nee"])
    p.add_argument("--max-depth", type=int, default=None, help="maximum bounces (default: unlimited)")
    p.add_argument("--rr-start-depth", type=int, default=None,
                   help="first bounce with Russian roulette (default 1; 0 = off, needs --max-depth)")
    p.add_argument("--mis", default="power", choices=["power", "balance"])
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--resolution", default=None, metavar="WxH", help="override the film resolution")
    p.add_argument("--png", default=None, metavar="PATH", help="also write an sRGB PNG preview")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_render)

    b = sub.add_parser("bench", help="benchmarks: the Cornell box (default) or the samplers",
                       description="Performance benchmarks; they print numbers and ratios, they do not fail.")
    b.add_argument("what", nargs="?", default="cornell", choices=["cornell", "samplers"])
    b.add_argument("--spp", type=int, default=64)
    b.add_argument("--resolution", type=int, default=256)
    b.add_argument("--max-depth", type=int, default=16)
    b.add_argument("--sampler", default="sobol")
    b.add_argument("--randomize", default=None)
    b.add_argument("--integrator", default="nee", choices=["path", "nee"])
    b.add_argument("--no-cycles", action="store_true", help="skip the Cycles comparison")
    b.set_defaults(func=cmd_bench)


def _load(path):
    from ..scene_io import load_scene
    from ..scenes import cornell_box
    return cornell_box() if path is None else load_scene(path)


def _parse_resolution(text):
    try:
        w, h = text.lower().split("x")
        w, h = int(w), int(h)
    except ValueError:
        raise ValueError(f"--resolution: expected WxH, e.g. 128x128, got {text!r}") from None
    if w < 1 or h < 1:
        raise ValueError(f"--resolution: width and height must be >= 1, got {text!r}")
    return w, h


def progress_bar(stream=sys.stderr, label=""):
    """A terminal progress callback for :func:`tracer.render`."""
    def show(p):
        width = 30
        filled = int(round(width * p.fraction))
        stream.write(f"\r{label}[{'#' * filled}{'.' * (width - filled)}] {p.done_spp}/{p.total_spp} spp "
                     f"· {p.samples_per_second / 1e6:.2f} M samples/s")
        if p.done_spp >= p.total_spp:
            stream.write("\n")
        stream.flush()
    return show


def cmd_render(args):
    from ..imageio import write_exr, write_png
    from ..render import render
    scene = _load(args.scene)
    if args.resolution:
        w, h = _parse_resolution(args.resolution)
        _rescale_film(scene, w, h)
    defaults = scene.render
    settings = dict(
        sampler=args.sampler or defaults.get("sampler", "sobol"),
        randomize=args.randomize if args.randomize is not None else defaults.get("randomize"),
        mapping=args.mapping or defaults.get("mapping", "per-pixel"),
        spp=args.spp if args.spp is not None else defaults.get("spp", 16),
        seed=args.seed if args.seed is not None else defaults.get("seed", 0),
        integrator=args.integrator or defaults.get("integrator", "path"),
        max_depth=args.max_depth if args.max_depth is not None else defaults.get("max_depth"),
        rr_start_depth=args.rr_start_depth if args.rr_start_depth is not None else defaults.get("rr_start_depth", 1),
        mis=args.mis, threads=args.threads)
    if not args.quiet and sys.stderr.isatty():
        settings["progress"] = progress_bar()
    t0 = time.perf_counter()
    result = render(scene, **settings)
    write_exr(args.output, result.image, result.params)
    if args.png:
        write_png(args.png, result.image)
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"{args.output}: {result.spp} spp · {result.params['sampler']}/{result.params['randomize']} · "
          f"{result.seconds:.2f} s ({time.perf_counter() - t0:.2f} s with start-up) · "
          f"{result.samples_per_second / 1e6:.2f} M samples/s · {result.dims_used} dimensions used")
    return 0


def _rescale_film(scene, w, h):
    scene.camera.width, scene.camera.height = w, h


def cmd_bench(args):
    if args.what == "samplers":
        from ..sampling import bench
        return bench.run(args) or 0
    from .bench_cornell import run
    return run(args) or 0
