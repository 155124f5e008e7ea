import os, numpy as np, pytest, bpy
import make_sample_scenes as samples
from cycles_compare import compare, render_cycles, render_lab
import test_cycles as tc

SEEDS = (11, 5003, 91, 77777)
NAME = os.environ.get("DIAG", "outdoor")
SPP = int(os.environ.get("DIAG_SPP", "512"))


def _build():
    if NAME == "sphere":
        sc = samples.build_outdoor(resolution=(64, 48), ground=4.0)
        lamp = bpy.data.objects["Lamp"]
        lamp.data.shadow_soft_size = float(os.environ.get("DIAG_RADIUS", "0.4"))
        lamp.location = (-1.0, -1.2, 1.0)
        if os.environ.get("DIAG_HARD"):
            lamp.data.use_soft_falloff = False
        return sc, 3
    if NAME == "glass":
        return samples.build_glossy(resolution=(64, 48), glass=True, dof=True, floor=3.0), 3
    build, _a, _b, bounces = tc.CASES[NAME]
    return build(), bounces


def test_diag(empty_scene, tmp_path):
    samples.reset()
    scene, bounces = _build()
    only = os.environ.get("DIAG_ONLY")
    if only:
        for ob in list(scene.objects):
            if ob.type == "LIGHT" and ob.name != only:
                bpy.data.objects.remove(ob)
        if only != "world":
            next(n for n in scene.world.node_tree.nodes if n.type == "BACKGROUND").inputs["Strength"].default_value = 0.0
    lab = [render_lab(scene, tmp_path / f"lab{s}.exr", SPP, s, bounces) for s in SEEDS]
    cyc = [render_cycles(scene, tmp_path / f"cyc{s}.exr", SPP, s, bounces) for s in SEEDS]
    np.save(f"/tmp/diag/{NAME}_lab.npy", np.stack(lab)); np.save(f"/tmp/diag/{NAME}_cyc.npy", np.stack(cyc))
    c = compare(lab, cyc)
    print(c.summary(NAME))
    la, cy = np.stack(lab), np.stack(cyc)
    a, b = la.mean(0), cy.mean(0)
    va = la.var(0, ddof=1) / 4; vb = cy.var(0, ddof=1) / 4
    B = 8
    h, w = a.shape[0] // B * B, a.shape[1] // B * B
    bl = lambda x: x[:h, :w].reshape(h // B, B, w // B, B, 3).sum(axis=(1, 3))
    z = (bl(a) - bl(b)) / np.sqrt(bl(va) + bl(vb) + 1e-30)
    np.set_printoptions(precision=1, suppress=True, linewidth=200)
    print("z"); print(z.sum(-1) / np.sqrt(3))
    print("rel diff % per block (G)"); print(100 * (bl(a) - bl(b))[..., 1] / np.maximum(bl(b)[..., 1], 1e-12))
