"""Scripted Sampling Lab renders -- the same from a Blender binary and from the bpy module.

Inside Blender (overrides after ``--``)::

    blender -b scene.blend --python addon/run.py -- --sampler halton --randomize owen --spp 64 -o out.exr
    blender -b scene.blend --python addon/run.py -- --sampler "oa-bush{strength=3}:jitter" --spp 27 -o out.exr

With the ``bpy`` module (no Blender binary; this is how the tests run it)::

    python addon/run.py scene.blend -- --sampler halton --randomize owen --spp 64 -o out.exr
    python addon/run.py scene.blend -E SAMPLING_LAB -o //render_ -F OPEN_EXR -f 1

The second form does what ``blender -b scene.blend -E SAMPLING_LAB -o //render_
-F OPEN_EXR -f 1`` does: render frame 1 with the settings stored in the file
and save it as ``//render_0001.exr``.  Overrides (``--sampler`` ...) change
``scene.sampling_lab`` for this run only; ``-o`` after ``--`` is the EXR the
engine writes with the render parameters in its header.

The add-on is used if it is enabled (installed extension); otherwise the
checkout this file belongs to is registered as the package ``sampling_lab``.
Exit status 0 on success, 2 with one line on stderr for bad arguments, a bad
file, missing packages (numba, OpenEXR: the line says what to install) or a
failed render.

With the bpy module the process is ours, so it ends with ``os._exit`` after
flushing its output and removing Blender's session temp folder: bpy 4.2.x
crashes (SIGSEGV, exit status 139) while the interpreter tears the module down
after any session that registered classes, which would turn a finished render
into a failure.  Inside a Blender binary the script returns to Blender as usual.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import pathlib
import sys

OVERRIDES = ("sampler", "sampler_options", "randomize", "mapping", "spp", "seed", "integrator", "max_depth",
             "rr_start_depth", "rr_threshold", "outline_samples", "threads")


class RunError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise RunError(f"{self.prog}: {message}")


def ensure_addon():
    """The Sampling Lab package with its classes registered (installed one first, else this checkout)."""
    import addon_utils
    import bpy
    for name in bpy.context.preferences.addons.keys():
        if name == "sampling_lab" or name.endswith(".sampling_lab"):
            return sys.modules[name]
    for mod in addon_utils.modules():
        if mod.__name__.endswith(".sampling_lab"):
            addon_utils.enable(mod.__name__, default_set=False)
            if mod.__name__ in sys.modules:
                return sys.modules[mod.__name__]
    if "sampling_lab" in sys.modules:
        pkg = sys.modules["sampling_lab"]
    else:
        root = pathlib.Path(__file__).resolve().parents[1]
        spec = importlib.util.spec_from_file_location("sampling_lab", root / "__init__.py",
                                                      submodule_search_locations=[str(root)])
        pkg = importlib.util.module_from_spec(spec)
        sys.modules["sampling_lab"] = pkg
        spec.loader.exec_module(pkg)
    if not hasattr(bpy.types.Scene, "sampling_lab"):
        pkg.register()
    return pkg


def override_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="addon/run.py --", description="Override the scene's Sampling Lab settings")
    ap.add_argument("--sampler", help="sampler name[{key=value,...}][:randomize], e.g. oa-bush{strength=3}:jitter")
    ap.add_argument("--sampler-options", dest="sampler_options",
                    help="the sampler's own options, key=value,... (Sampler Options), e.g. strength=3")
    ap.add_argument("--randomize")
    ap.add_argument("--mapping")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--integrator")
    ap.add_argument("--max-depth", dest="max_depth", type=int)
    ap.add_argument("--rr-start-depth", dest="rr_start_depth", type=int)
    ap.add_argument("--rr-threshold", dest="rr_threshold", type=float)
    ap.add_argument("--outline-samples", dest="outline_samples", type=int)
    ap.add_argument("--threads", type=int)
    ap.add_argument("--frame", type=int, help="frame to render (default: the file's current frame)")
    ap.add_argument("--scene", help="scene name (default: the active scene)")
    ap.add_argument("-o", "--output", help="EXR file the engine writes (render parameters in its header)")
    ap.add_argument("--export", help="also write the exported scene file (.json + .npz) for python -m tracer")
    ap.add_argument("--no-render", action="store_true", help="only export (with --export)")
    return ap


def blender_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="addon/run.py", description="Blender-style arguments for the bpy module")
    ap.add_argument("blend", help=".blend file to open")
    ap.add_argument("-E", "--engine", default=None, help="render engine (e.g. SAMPLING_LAB)")
    ap.add_argument("-o", "--render-output", dest="render_output", help="render output path (as blender -o)")
    ap.add_argument("-F", "--render-format", dest="render_format", help="image format (as blender -F)")
    ap.add_argument("-f", "--render-frame", dest="render_frame", type=int,
                    help="render this frame and save it (as blender -f)")
    return ap


def split_sampler_label(pkg, args) -> None:
    """``--sampler oa-bush{strength=3}:jitter`` -> sampler, Sampler Options and randomization
    (tracer/base/labels.py reads the label); the same option or randomization also given by its own
    flag with another value is refused (RunError naming both)."""
    if not args.sampler:
        return
    labels = importlib.import_module(pkg.__name__ + ".tracer.base.labels")
    try:
        name, options, randomize = labels.parse_sampler_text(args.sampler)
        given = labels.canonical_options(args.sampler_options or "")
    except ValueError as exc:
        raise RunError(f"--sampler: {exc}") from None
    if randomize is not None:
        if args.randomize is not None and args.randomize != randomize:
            raise RunError(f"--sampler {args.sampler} names the randomization {randomize!r} and --randomize "
                           f"{args.randomize!r} another: give it once")
        args.randomize = randomize
    if options:
        if given and given != options:
            raise RunError(f"--sampler {args.sampler} gives the options {labels.format_options(options)!r} and "
                           f"--sampler-options {args.sampler_options!r}: give them once")
        args.sampler_options = labels.format_options(options)
    args.sampler = name


def apply_overrides(scene, args) -> None:
    """Set ``scene.sampling_lab`` from parsed overrides; unknown enum values give one clear error."""
    s = scene.sampling_lab
    for name in OVERRIDES:
        value = getattr(args, name)
        if value is None:
            continue
        prop = s.bl_rna.properties[name]
        if prop.type == "ENUM":
            valid = [item.identifier for item in prop.enum_items]
            if value not in valid:
                raise RunError(f"--{name.replace('_', '-')}: unknown value {value!r}; valid: {', '.join(valid)}")
        elif prop.type in ("INT", "FLOAT") and not (prop.hard_min <= value <= prop.hard_max):
            raise RunError(f"--{name.replace('_', '-')}: {value} is outside [{prop.hard_min}, {prop.hard_max}]")
        setattr(s, name, value)
    if args.output:
        s.exr_path = os.path.abspath(args.output)


def render_frame(scene, frame=None, save_path=None) -> None:
    import bpy
    if frame is not None:
        scene.frame_set(frame)
    try:
        bpy.ops.render.render(write_still=False, scene=scene.name)
    except RuntimeError as exc:
        raise RunError(str(exc).strip().splitlines()[-1] if str(exc).strip() else "render failed") from exc
    if save_path:
        os.makedirs(os.path.dirname(save_path) or ".", exist_ok=True)
        bpy.data.images["Render Result"].save_render(save_path, scene=scene)
        print(f"Saved: '{save_path}'", flush=True)


def preflight(pkg, scene, render: bool) -> None:
    """The checks of the add-on's ``prepare_render`` before anything is exported or rendered:
    the tracer's packages (numba, OpenEXR: what to install) when rendering, and the scene's
    settings after the overrides.  RunError with the add-on's one line."""
    prepare = importlib.import_module(pkg.__name__ + ".addon.prepare")
    try:
        prepare.check(scene, render=render)
    except prepare.PrepareError as exc:
        raise RunError(str(exc)) from None


def leave(code: int) -> None:
    """End the process with ``code``.

    Inside a Blender binary: return to Blender (``sys.exit`` on failure).  With
    the bpy module the process is ours: flush, remove Blender's session temp
    folder (bpy's own exit would), and ``os._exit`` before the interpreter tears
    bpy down -- bpy 4.2.x crashes there with SIGSEGV (status 139) after any
    session that registered classes, whatever the script did.
    """
    import bpy
    if bpy.app.binary_path:
        if code:
            sys.exit(code)
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    tmp = bpy.app.tempdir
    if tmp and os.path.basename(os.path.normpath(tmp)).startswith("blender_"):
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)
    os._exit(code)


def main(argv=None) -> int:
    import bpy
    argv = list(sys.argv[1:] if argv is None else argv)
    in_blender = bool(bpy.app.binary_path)
    if in_blender:
        # blender -b file.blend --python addon/run.py -- OVERRIDES
        argv = argv[argv.index("--") + 1:] if "--" in argv else []
        head, tail = [], argv
    elif "--" in argv:
        i = argv.index("--")
        head, tail = argv[:i], argv[i + 1:]
    else:
        head, tail = argv, []
    try:
        pkg = ensure_addon()             # before opening the file: its engine and settings are known
        if not in_blender:
            b = blender_parser().parse_args(head)
            if not os.path.isfile(b.blend):
                raise RunError(f"{b.blend}: no such .blend file")
            try:
                bpy.ops.wm.open_mainfile(filepath=os.path.abspath(b.blend), load_ui=False)
            except RuntimeError as exc:
                raise RunError(f"{b.blend}: cannot open: {exc}") from exc
        else:
            b = None
        o = override_parser().parse_args(tail)
        scene = bpy.data.scenes.get(o.scene) if o.scene else bpy.context.scene
        if scene is None:
            raise RunError(f"--scene: no scene named {o.scene!r}; scenes: {', '.join(bpy.data.scenes.keys())}")
        if b is not None and b.engine:
            scene.render.engine = b.engine
        elif tail:
            scene.render.engine = "SAMPLING_LAB"
        split_sampler_label(pkg, o)
        apply_overrides(scene, o)
        save_path = None
        frame = o.frame
        if b is not None and b.render_output is not None:
            scene.render.filepath = b.render_output
        if b is not None and b.render_format:
            scene.render.image_settings.file_format = b.render_format
        if b is not None and b.render_frame is not None:
            frame = b.render_frame
            scene.frame_set(frame)
            save_path = bpy.path.abspath(scene.render.frame_path(frame=frame))
        elif b is not None and not tail:
            raise RunError("nothing to do: give -f FRAME (as blender) or overrides after --")
        ours = scene.render.engine == "SAMPLING_LAB"
        if ours or o.export:
            preflight(pkg, scene, render=ours and not o.no_render)
        if o.export:
            if frame is not None:
                scene.frame_set(frame)
            with bpy.context.temp_override(scene=scene):
                if bpy.ops.sampling_lab.export_scene(filepath=os.path.abspath(o.export)) != {"FINISHED"}:
                    raise RunError(f"--export: could not export to {o.export}")
        if not o.no_render:
            render_frame(scene, frame, save_path)
    except RunError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    leave(main())
