"""Film a real recorded motion with three virtual cameras and recover it without calibration.

    python examples/capture_real_motion.py [MOTION_FILE]

Default: the sit-to-stand trial of ../shared/data (any C3D, TRC or BVH file works).
"""

import sys
from pathlib import Path

from factorcap.capture import format_report, recover
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.io import read_motion
from factorcap.synth import make_scene

DEFAULT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "sit_to_stand" / \
    "opencap_STS1_sit_to_stand_x5.trc"

path = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
truth = read_motion(path)
print(f"{path.name}: {truth}")
scene = make_scene(truth, n_cameras=3, model="perspective", noise_px=1.0, seed=0)
rec = recover(scene.tracks)  # no calibration: cameras and shape from the images alone
print(format_report(rec.report))
err = aligned_error(rec.motion, scene.truth)
print(f"RMSE after similarity alignment: {1000 * err.rmse:.1f} mm (median {1000 * err.median:.1f} mm), "
      f"mirrored: {is_mirrored(rec.motion, scene.truth)}")
