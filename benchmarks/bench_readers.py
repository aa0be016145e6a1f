"""Speed of the text readers against the pandas floor, side by side in one run.

For each format a file is generated in a temporary folder, then read by factorcap's reader and by
the floor: ``pandas.read_csv`` of the same file plus the build of the canonical array (for tracks:
factorize the camera and point columns, allocate the NaN array, scatter the rows). The ratio
ours / floor is printed (best of ``--repeat`` runs each).

- native tracks CSV: 20,000 frames x 40 points x 4 cameras (3.2 M rows), written with pandas in the
  native layout (``# rate=...`` line, ``frame,camera,point,x,y,confidence``);
- TRC: ``--trc-frames`` frames x 60 markers, tab-separated, 6 decimals (about 100 MB by default);
- motion CSV: the same motion as a wide CSV.

Run: ``python benchmarks/bench_readers.py [--frames 20000] [--trc-frames 60000] [--repeat 2]``
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from factorcap.io.motion_csv import read_motion_csv
from factorcap.io.tracks_csv import read_tracks_csv
from factorcap.io.trc import read_trc

from timing import best_of




def write_native_tracks(path: Path, n_frames: int, n_points: int, n_cams: int, rng) -> int:
    f, c, p = np.meshgrid(np.arange(n_frames), np.arange(n_cams), np.arange(n_points), indexing="ij")
    n = f.size
    df = pd.DataFrame({"frame": f.ravel(), "camera": np.array([f"cam{i:02d}" for i in range(n_cams)])[c.ravel()],
                       "point": np.array([f"P{i}" for i in range(n_points)])[p.ravel()],
                       "x": rng.uniform(0, 1920, n).round(3), "y": rng.uniform(0, 1080, n).round(3),
                       "confidence": rng.uniform(0, 1, n).round(4)})
    with open(path, "w") as fh:
        fh.write(f"# rate=60.0 n_frames={n_frames} image_size=1920x1080\n")
        df.to_csv(fh, index=False)
    return n


def floor_tracks(path: Path):
    df = pd.read_csv(path, comment="#")
    cc, cams = pd.factorize(df["camera"])
    pc, pts = pd.factorize(df["point"])
    f = df["frame"].to_numpy()
    xy = np.full((len(cams), f.max() + 1, len(pts), 2), np.nan)
    xy[cc, f, pc] = df[["x", "y"]].to_numpy()
    conf = np.full(xy.shape[:3], np.nan)
    conf[cc, f, pc] = df["confidence"].to_numpy()
    return xy


def write_trc_and_csv(trc: Path, csv: Path, n_frames: int, n_points: int, rng):
    pts = rng.normal(0, 500, (n_frames, n_points, 3)).round(6)
    pts[rng.random(pts.shape[:2]) < 0.01] = np.nan  # 1 % of the samples missing
    pts = pts.reshape(n_frames, 3 * n_points)
    labels = [f"M{i}" for i in range(n_points)]
    with open(trc, "w") as fh:
        fh.write(f"PathFileType\t4\t(X/Y/Z)\t{trc.name}\n")
        fh.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n")
        fh.write(f"100\t100\t{n_frames}\t{n_points}\tmm\t100\t1\t{n_frames}\n")
        fh.write("Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in labels).rstrip("\t") + "\n")
        fh.write("\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, n_points + 1)) + "\n\n")
        frame = pd.DataFrame(pts)
        frame.insert(0, "t", np.arange(n_frames) / 100.0)
        frame.insert(0, "f", np.arange(1, n_frames + 1))
        frame.to_csv(fh, sep="\t", header=False, index=False, na_rep="")
    with open(csv, "w") as fh:
        fh.write("# factorcap motion: units=mm rate=100.0 up_axis=+Y\n")
        frame = pd.DataFrame(pts, columns=[f"{lab}_{c}" for lab in labels for c in "xyz"])
        frame.insert(0, "time", np.arange(n_frames) / 100.0)
        frame.insert(0, "frame", np.arange(n_frames))
        frame.to_csv(fh, index=False, na_rep="")


def floor_trc(path: Path, n_points: int):
    df = pd.read_csv(path, sep="\t", skiprows=6, header=None)
    return df.to_numpy()[:, 2:].reshape(len(df), n_points, 3)


def floor_csv(path: Path, n_points: int):
    df = pd.read_csv(path, comment="#")
    return df.to_numpy()[:, 2:].reshape(len(df), n_points, 3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--trc-frames", type=int, default=60000)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        tracks = tmp / "tracks.csv"
        n_rows = write_native_tracks(tracks, args.frames, 40, 4, rng)
        mb = tracks.stat().st_size / 1e6
        t_floor, xy = best_of(lambda: floor_tracks(tracks), args.repeat)
        t_ours, tr = best_of(lambda: read_tracks_csv([tracks]), args.repeat)
        assert np.array_equal(tr.xy, xy, equal_nan=True)
        print(f"tracks CSV {args.frames} x 40 x 4 ({n_rows:,} rows, {mb:.0f} MB): "
              f"factorcap {t_ours:.2f} s, pandas floor {t_floor:.2f} s, ratio {t_ours / t_floor:.2f}")
        trc, csv = tmp / "m.trc", tmp / "m.csv"
        write_trc_and_csv(trc, csv, args.trc_frames, 60, rng)
        for name, path, reader, floor in (("TRC", trc, read_trc, floor_trc),
                                          ("motion CSV", csv, read_motion_csv, floor_csv)):
            mb = path.stat().st_size / 1e6
            t_floor, pts = best_of(lambda: floor(path, 60), args.repeat)
            t_ours, m = best_of(lambda: reader(path), args.repeat)
            assert np.array_equal(m.points, pts, equal_nan=True)
            print(f"{name} {args.trc_frames} frames x 60 markers ({mb:.0f} MB): factorcap "
                  f"{t_ours:.2f} s ({mb / t_ours:.0f} MB/s), pandas floor {t_floor:.2f} s "
                  f"({mb / t_floor:.0f} MB/s), ratio {t_ours / t_floor:.2f}")


if __name__ == "__main__":
    main()
