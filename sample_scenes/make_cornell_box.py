"""Write sample_scenes/cornell_box.json (+ .npz) from tracer.scene.scenes.cornell_box().

Run from the repository root:  python sample_scenes/make_cornell_box.py
"""
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from tracer.scene.scene_io import save_scene  # noqa: E402
from tracer.scene.scenes import cornell_box  # noqa: E402

if __name__ == "__main__":
    print(save_scene(cornell_box(), HERE / "cornell_box.json"))
