"""Cut two primitives out of a real take, put them in different frames and scales, and connect them.

    python examples/compose_primitives.py [OUTPUT_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from factorcap import SimilarityTransform
from factorcap.compose import connect
from factorcap.compose.output import write_composed
from factorcap.io import read_motion

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("example_output")
out.mkdir(exist_ok=True)

take = read_motion(DATA / "sit_to_stand" / "opencap_STS1_sit_to_stand_x5.trc")
stand_up = take.frames(30, 111)   # a rise from the chair (MANIFEST: frames 44-77)
sit_down = take.frames(100, 170)  # and the sit-down after it
# the second primitive as a separate capture would give it: another frame and scale
rng = np.random.default_rng(1)
q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
q *= np.sign(np.linalg.det(q))
T = SimilarityTransform.from_parts(0.7, q, [300.0, -50.0, 900.0])
moved = sit_down.with_points(T(sit_down.points))

composed = connect([stand_up, moved], transition="hermite", names=["stand_up", "sit_down"])
print(composed.motion, [s["name"] for s in composed.segments])
seam = composed.segments[2]
print(f"recovered scale {seam['scale']:.3f} (truth {1 / 0.7:.3f}); paper matrix T of the second "
      "primitive (C' = C T, Eq. 11):")
print(np.round(np.array(seam["transform_paper"]), 3))
paths = write_composed(composed, out / "stand_then_sit.c3d")
print("wrote", *paths)
