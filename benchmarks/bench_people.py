"""Several people: association accuracy, per-person 3-D accuracy against recovering each alone,
speed, and the real 4-camera recording with its bystander.

Synthetic scenes (:func:`factorcap.capture.people.scene.people_scene`): real motions of
../shared/data (CMU karate, HDM05 gestures, HDM05 hop/crawl; 22 of their markers as the
"keypoints", 60 Hz) kept in place and walked along straight paths that cross, filmed by 3 or 4
virtual pinhole cameras (f 1000-1500 px, 1920 x 1080) with 2 px noise, 3 % missing keypoints,
2 % missing people, 5 % of detections carrying another person's identity and the order of the
detections in each frame shuffled. The association never reads the identities.

- ``right``: share of the true detections assigned to the right person (each found person mapped
  to the true person most of its detections belong to; unassigned counts as wrong);
- ``together``: RMSE (mm, similarity-aligned per person) of each person from ``recover_people``
  (the main person self-calibrated with the others in the bundle adjustment, the others
  triangulated with those cameras); ``alone``: the same person's correctly assigned tracks through
  the single-person pipeline (``recover`` + ``self_calibrate``); ``ratio`` = together / alone.

Seeds 11-14 are reported; the thresholds of the association were set on seed 1.
Run: ``python benchmarks/bench_people.py [--frames 300] [--skip-real] [--skip-speed]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from factorcap.capture import capture
from factorcap.capture.people import associate_people
from factorcap.capture.people.recover import format_people, recover_people
from factorcap.capture.people.scene import (assignment_accuracy, people_scene, real_scene_motions,
                                            true_slots)
from factorcap.evaluate import aligned_error
from factorcap.io import read_detections
from factorcap.testing import TRIAL, error_against_reference, load_multicam

CASES = {"2p 3c": (2, 3), "2p 4c": (2, 4), "3p 3c": (3, 3), "3p 4c": (3, 4)}


def alone(tracks):
    return capture(tracks, model="pinhole", robust=True).motion


def run_case(name, n_people, n_cameras, n_frames, seed):
    scene = people_scene(real_scene_motions(n_people, n_frames), n_cameras, seed=seed)
    t = time.perf_counter()
    res = recover_people(scene.detections, "pinhole", people="all")
    seconds = time.perf_counter() - t
    right, mapping = assignment_accuracy(scene, res.association.labels)
    rows = []
    for p, rec in enumerate(res.recoveries):
        k = mapping.get(p, -1)
        if rec is None or k < 0:
            continue
        together = aligned_error(rec.motion, scene.truth[k]).rmse * 1000
        solo = aligned_error(alone(scene.detections.tracks_of(true_slots(scene, k))),
                             scene.truth[k]).rmse * 1000
        rows.append((p + 1, k, together, solo))
    extra = len(res.recoveries) - n_people
    print(f"{name} seed {seed}: {scene.info['detections']} detections, closest {scene.info['closest_m']:.2f} m,"
          f" median {scene.info['median_distance_m']:.2f} m apart, {scene.info['swapped_ids']} swapped ids,"
          f" {scene.info['missing_people']} missing | right {100 * right:.2f} % | people found "
          f"{len(res.recoveries)} (extra {extra}), single-view {len(res.association.single_view)} | "
          f"{seconds:.1f} s")
    for p, k, tog, solo in rows:
        print(f"    person {p} = truth {k}: together {tog:6.1f} mm, alone {solo:6.1f} mm, ratio {tog / solo:.3f}")
    return right, [r[2] / r[3] for r in rows]


def speed():
    scene = people_scene(real_scene_motions(3, 1000), 4, seed=21)
    t = time.perf_counter()
    assoc = associate_people(scene.detections)
    total = time.perf_counter() - t
    walls, cpus = [], []
    for _ in range(3):
        t, c = time.perf_counter(), time.process_time()
        again = associate_people(scene.detections, cameras=assoc.cameras)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    right, _ = assignment_accuracy(scene, again.labels)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"speed, 4 cameras x 1000 frames x 3 people: association {min(walls):.2f} s wall, "
          f"{min(cpus):.2f} s CPU (best of 3; load average {load:.1f} on {os.cpu_count()} cores) with "
          f"the bootstrap's cameras (right {100 * right:.2f} %); bootstrap (tracklets, rank-3 "
          f"search, self-calibration) {assoc.info['seconds']['bootstrap']:.1f} s wall; all "
          f"{total:.1f} s wall")


def real():
    det = read_detections(sorted((TRIAL / "pose").glob("cam0*_json")), rate=60,
                          image_sizes=(1088, 1920))
    res = recover_people(det, "pinhole", people="all")
    tracks, ref = load_multicam()
    e = error_against_reference(res.recoveries[0].motion, ref)
    same = np.isclose(res.association.people[0].xy, tracks.xy, equal_nan=True).all(axis=(2, 3))
    single = alone(tracks)
    e1 = error_against_reference(single, ref)
    print("real 4-camera recording (pose2sim S00 balancing), pinhole:")
    print("  " + format_people(res.report).replace("\n", "\n  "))
    print(f"  main person vs reference TRC: {1000 * e.rmse:.1f} / {1000 * e.median:.1f} mm (RMSE / median); "
          f"single-person pipeline on the reader's main subject: {1000 * e1.rmse:.1f} / "
          f"{1000 * e1.median:.1f} mm; main person's detection = the reader's choice in "
          f"{int(same.sum())}/{same.size} camera-frames")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--seeds", type=int, nargs="+", default=[11])
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--skip-real", action="store_true")
    ap.add_argument("--skip-speed", action="store_true")
    args = ap.parse_args()
    rights, ratios = [], []
    for seed in args.seeds:
        for name in args.cases:
            r, q = run_case(name, *CASES[name], args.frames, seed)
            rights.append(r)
            ratios += q
    if rights:
        print(f"worst: right {100 * min(rights):.2f} % (target >= 99 %), ratio {max(ratios):.3f} "
              "(target <= 1.1)")
    if not args.skip_speed:
        speed()
    if not args.skip_real:
        real()


if __name__ == "__main__":
    main()
