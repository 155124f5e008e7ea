"""Render settings of the Sampling Lab engine: ``scene.sampling_lab``.

Every enum item has an explicit integer id (stored in .blend files) so items
can be reordered or renamed without breaking saved scenes.  Identifiers are the
tracer's own names, so ``scene.sampling_lab.sampler = "halton"`` and
``--sampler halton`` mean the same thing.
"""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty, IntProperty, PointerProperty, StringProperty

# Blender 5.0+ warns when a "//" path is stored in a path property not declared blend-relative;
# 4.2 does not know the option.
BLEND_RELATIVE_PATH = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (5, 0, 0) else set()

# (identifier, label, description, integer id)
SAMPLERS = (
    ("random", "Random (PCG)", "Independent pseudo-random numbers from a hashed PCG stream", 0),
    ("xorshift", "Xorshift", "Marsaglia's xorshift pseudo-random generator", 1),
    ("mt19937", "Mersenne Twister", "MT19937 pseudo-random generator", 2),
    ("rand15", "Bad rand()", "A 15-bit libc-style linear congruential rand(), shown for contrast", 3),
    ("stratified", "Stratified", "Jittered stratification of each 2D pair of dimensions", 4),
    ("latin-hypercube", "Latin Hypercube", "One sample per row and column in every dimension", 5),
    ("halton", "Halton", "Radical inverses in successive prime bases", 6),
    ("hammersley", "Hammersley", "Halton with the sample index as first coordinate (needs the sample count)", 7),
    ("sobol", "Sobol", "Sobol (0,2)-sequence with Joe-Kuo direction numbers", 8),
    ("lattice", "Rank-1 Lattice", "Rank-1 lattice rule with a Korobov-type generating vector", 9),
    ("cmj", "Correlated Multi-Jittered", "Kensler's correlated multi-jittered 2D sets", 10),
    ("pmj02", "Progressive Multi-Jittered (0,2)", "Christensen et al.'s progressive multi-jittered (0,2) sequence", 11),
    ("padded", "Padded 2D", "2D sets shuffled independently per dimension pair", 12),
    ("zsobol", "Z-Sobol", "Ahmed and Wonka's blue-noise Z-ordered Sobol (pbrt-v4 ZSobolSampler)", 13),
)

RANDOMIZATIONS = (
    ("none", "None", "Deterministic points, no randomization", 0),
    ("cranley-patterson", "Cranley-Patterson", "Random toroidal shift of every point", 1),
    ("digit-shift", "Digital Shift", "Random digit-wise addition (XOR in base 2)", 2),
    ("permute-digits", "Random Digit Permutations", "A random permutation of the digits per dimension and digit", 3),
    ("faure", "Faure Permutations", "Faure's deterministic digit permutations (Halton family)", 4),
    ("owen", "Owen Scrambling", "Nested uniform digit scrambling (Owen 1995, hashed)", 5),
    ("jitter", "Jitter", "Uniform random offset inside each stratum", 6),
    ("owen-exact", "Owen Scrambling (Exact)", "Owen scrambling with a random permutation per tree node "
     "(slower, exact distribution)", 7),
)

MAPPINGS = (
    ("per-pixel", "Per Pixel", "Each pixel takes its own sample sequence, decorrelated by a hash of the pixel", 0),
    ("global", "Global", "One sequence spans the whole image; pixel coordinates come from the first two dimensions", 1),
)

INTEGRATORS = (
    ("path", "Path (BSDF Sampling)", "BSDF sampling only: light is found when a path hits it; "
     "point and spot lights without a radius and suns of zero angle cannot be hit and stay black", 0),
    ("nee", "Next-Event Estimation", "Light sampling combined with BSDF sampling by multiple importance sampling", 1),
)

# (randomizations, mappings, default randomization) of each sampler.  The
# tracer's tracer.samplers() is the source of truth; the enum needs the table at
# registration (without importing Numba), and tests/blender/test_engine.py
# checks that it matches the tracer.
SAMPLER_CAPABILITIES = {
    "random": (("none",), ("per-pixel",), "none"),
    "xorshift": (("none",), ("per-pixel",), "none"),
    "mt19937": (("none",), ("per-pixel",), "none"),
    "rand15": (("none",), ("per-pixel",), "none"),
    "halton": (("none", "cranley-patterson", "digit-shift", "permute-digits", "faure", "owen"),
               ("per-pixel", "global"), "permute-digits"),
    "sobol": (("none", "cranley-patterson", "digit-shift", "permute-digits", "owen", "owen-exact"),
              ("per-pixel", "global"), "owen"),
    "stratified": (("jitter", "cranley-patterson", "none"), ("per-pixel",), "jitter"),
    "latin-hypercube": (("jitter", "cranley-patterson", "none"), ("per-pixel",), "jitter"),
    "hammersley": (("none", "cranley-patterson", "digit-shift", "permute-digits", "faure", "owen"),
                   ("per-pixel",), "permute-digits"),
    "lattice": (("cranley-patterson", "none"), ("per-pixel",), "cranley-patterson"),
    "cmj": (("jitter", "cranley-patterson", "none"), ("per-pixel",), "jitter"),
    "pmj02": (("digit-shift", "owen", "cranley-patterson", "none"), ("per-pixel",), "digit-shift"),
    "padded": (("owen", "owen-exact", "digit-shift"), ("per-pixel",), "owen"),
    "zsobol": (("owen", "owen-exact", "digit-shift", "none"), ("per-pixel",), "owen"),
}
VALID_RANDOMIZATIONS = {name: cap[0] for name, cap in SAMPLER_CAPABILITIES.items()}
VALID_MAPPINGS = {name: cap[1] for name, cap in SAMPLER_CAPABILITIES.items()}


def combination_problem(sampler: str, randomize: str, mapping: str = "per-pixel") -> str | None:
    """Why ``sampler`` + ``randomize`` + ``mapping`` cannot be rendered, or None when it can."""
    valid = VALID_RANDOMIZATIONS.get(sampler)
    if valid is None:
        return f"unknown sampler {sampler!r}"
    if randomize not in valid:
        return f"{sampler} does not support {randomize} randomization; choose one of: {', '.join(valid)}"
    if mapping not in VALID_MAPPINGS[sampler]:
        return f"{sampler} does not support the {mapping} mapping; choose one of: {', '.join(VALID_MAPPINGS[sampler])}"
    return None


def _sampler_changed(self, context):
    """Switching sampler keeps the randomization when it is valid, else takes the sampler's default."""
    rands, maps, default = SAMPLER_CAPABILITIES[self.sampler]
    if self.randomize not in rands:
        self.randomize = default
    if self.mapping not in maps:
        self.mapping = maps[0]


class SamplingLabSettings(bpy.types.PropertyGroup):
    """Sampler and integrator of a Sampling Lab render (``scene.sampling_lab``)."""

    sampler: EnumProperty(name="Sampler", items=SAMPLERS, default="sobol", update=_sampler_changed,
                          description="Point set or sequence that drives every random number of a path")
    randomize: EnumProperty(name="Randomization", items=RANDOMIZATIONS, default="owen",
                            description="How the sampler's points are randomized between pixels and seeds")
    mapping: EnumProperty(name="Mapping", items=MAPPINGS, default="per-pixel",
                          description="How sample indices are assigned to pixels")
    spp: IntProperty(name="Samples", default=16, min=1, max=1 << 20, soft_max=4096,
                     description="Samples per pixel")
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the randomization")
    integrator: EnumProperty(name="Integrator", items=INTEGRATORS, default="nee",
                             description="Light transport estimator")
    max_depth: IntProperty(name="Max Depth", default=0, min=0, max=1024, soft_max=64,
                           description="Most scattering events per path (Cycles' Max Bounces + 1); "
                                       "0 = no limit (Russian roulette ends paths)")
    rr_start_depth: IntProperty(name="Russian Roulette From", default=1, min=0, max=1024, soft_max=64,
                                description="First bounce at which Russian roulette may end paths "
                                            "(1 = from the first bounce); 0 = off, which needs a Max Depth")
    threads: IntProperty(name="Threads", default=0, min=0, max=1024,
                         description="Worker threads of the tracer; 0 = the add-on preference's "
                                     "Default Threads (all cores unless set)")
    exr_path: StringProperty(name="EXR Output", subtype="FILE_PATH", default="", options=BLEND_RELATIVE_PATH,
                             description="Where the finished image is written as EXR with the render "
                                         "parameters in its header; empty = next to the .blend file "
                                         "(//sampling_lab_<scene>.exr) or the add-on's user folder")


CLASSES = (SamplingLabSettings,)


_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    bpy.types.Scene.sampling_lab = PointerProperty(type=SamplingLabSettings, name="Sampling Lab",
                                                   description="Sampling Lab render settings")


def unregister():
    del bpy.types.Scene.sampling_lab
    _unregister_classes()
