"""Writing synthetic multi-person detections as DeepLabCut multi-animal CSV files (one per camera)."""

from pathlib import Path

import numpy as np


def write_dlc_multi(scene, folder: Path, swap: float = 0.05, seed: int = 0) -> list:
    """One multi-animal CSV per camera: individual k = true person k, its columns exchanged with
    another's in ``swap`` of the camera-frames (a tracker's identity swap). Returns the paths."""
    rng = np.random.default_rng(seed)
    det = scene.detections
    n = int(scene.person.max()) + 1
    labels = det.point_labels
    paths = []
    for c, name in enumerate(det.camera_names):
        head = [["scorer"], ["individuals"], ["bodyparts"], ["coords"]]
        for k in range(n):
            for p in labels:
                for coord in ("x", "y", "likelihood"):
                    head[0].append("DLC")
                    head[1].append(f"ind{k + 1}")
                    head[2].append(p)
                    head[3].append(coord)
        lines = [",".join(h) for h in head]
        for t in range(det.n_frames):
            order = np.arange(n)
            if n > 1 and rng.random() < swap:
                i, j = rng.choice(n, 2, replace=False)
                order[[i, j]] = order[[j, i]]
            row = [str(t)]
            for k in order:
                slot = np.flatnonzero(scene.person[c, t] == k)
                for q in range(len(labels)):
                    if slot.size and np.isfinite(det.xy[c, t, slot[0], q, 0]):
                        x, y = det.xy[c, t, slot[0], q]
                        row += [f"{x:.3f}", f"{y:.3f}", f"{det.confidence[c, t, slot[0], q]:.3f}"]
                    else:
                        row += ["", "", "0"]
            lines.append(",".join(row))
        path = folder / f"{name}.csv"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        paths.append(path)
    return paths
