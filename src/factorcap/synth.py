"""Synthetic scenes: a built-in human, virtual camera rigs and their 2-D tracks.

Used by the demo, the tests and the benchmarks alike (as kornia's ``generate_scene``). Geometry is
in metres with +Y up; the built-in human faces +X with its right side towards +Z (the OpenSim
convention: right = forward x up).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .cameras import AffineCamera, PinholeCamera
from .errors import FactorcapError
from .motion import Motion
from .tracks import Tracks

__all__ = [
    "DEMO_LABELS",
    "demo_motion",
    "walk_motion",
    "virtual_rig",
    "turned_rig",
    "project_motion",
    "Scene",
    "make_scene",
    "CAMERA_MODELS",
]

CAMERA_MODELS = ("orthographic", "weak-perspective", "perspective")

DEMO_LABELS = [
    "LFHD", "RFHD", "LBHD", "RBHD", "C7", "CLAV", "LSHO", "RSHO", "LELB", "RELB", "LWRA", "RWRA",
    "LASI", "RASI", "LPSI", "RPSI", "LKNE", "RKNE", "LANK", "RANK", "LHEE", "RHEE", "LTOE", "RTOE",
]

# segment lengths of the built-in human (m)
_THIGH, _SHANK, _TRUNK, _UPPER_ARM, _FOREARM = 0.45, 0.43, 0.50, 0.30, 0.27
_ANKLE_HEIGHT = 0.08


def _smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3 - 2 * u)


def _bump(u):
    """0 at u=0 and u=1, 1 at u=0.5, smooth."""
    u = np.clip(u, 0.0, 1.0)
    return np.sin(np.pi * u) ** 2


def _sag(angle, x, y):
    """Rotate sagittal-plane offsets (x forward, y up) by a forward lean ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return x * c + y * s, -x * s + y * c


def demo_motion(rate: float = 24.0, duration: float = 10.0) -> Motion:
    """The built-in human: sits on a chair, stands up, then raises the right hand.

    The paper's experiment (section 4): a standing-up motion from a chair followed by a
    raising-hand motion, 24 frames per second, 10 s (240 frames), 24 Plug-in-Gait markers (the paper
    had 17-18 feature points).

    Returns
    -------
    Motion
        ``points`` of shape (round(rate * duration), 24, 3) in m, +Y up, facing +X, right side +Z.
        ``metadata["phases"]`` gives the frame ranges of the two primitive motions.
    """
    n = int(round(rate * duration))
    t = np.arange(n) / rate
    rise = _smooth((t - 1.0) / 3.0)  # 1 s seated, 3 s standing up
    lean_extra = _bump((t - 1.0) / 3.0)
    raise_ = _smooth((t - 5.5) / 2.5)  # raise the right hand from 5.5 s to 8 s
    sway = 0.01 * np.sin(2 * np.pi * 0.3 * t)  # a little postural sway

    theta_t = np.deg2rad(90.0) * (1 - rise)  # thigh from horizontal to vertical
    theta_s = np.deg2rad(12.0) * lean_extra  # shank tips forward while rising
    phi = np.deg2rad(8.0) * (1 - rise) + np.deg2rad(38.0) * lean_extra + 0.02 * np.sin(t)
    ankle_x = 0.0 + sway * 0.2
    knee_x = ankle_x + _SHANK * np.sin(theta_s)
    knee_y = _ANKLE_HEIGHT + _SHANK * np.cos(theta_s)
    hip_x = knee_x - _THIGH * np.sin(theta_t)
    hip_y = knee_y + _THIGH * np.cos(theta_t)
    pel_x, pel_y = hip_x + sway, hip_y + 0.03
    tilt = 0.5 * phi

    alpha_r = np.deg2rad(8.0) + np.deg2rad(162.0) * raise_  # right shoulder flexion
    beta_r = np.deg2rad(15.0) * (1 - raise_) + np.deg2rad(5.0)  # right elbow flexion
    alpha_l = np.deg2rad(8.0) + np.deg2rad(10.0) * lean_extra
    beta_l = np.deg2rad(20.0) * np.ones(n)

    pts = np.zeros((n, len(DEMO_LABELS), 3))

    def put(label, x, y, z):
        k = DEMO_LABELS.index(label)
        pts[:, k, 0], pts[:, k, 1], pts[:, k, 2] = x, y, z

    for side, z in (("L", -1.0), ("R", 1.0)):
        dx, dy = _sag(tilt, 0.09, 0.02)
        put(f"{side}ASI", pel_x + dx, pel_y + dy, z * 0.12)
        dx, dy = _sag(tilt, -0.10, 0.05)
        put(f"{side}PSI", pel_x + dx, pel_y + dy, z * 0.05)
        put(f"{side}KNE", knee_x, knee_y, z * 0.13)
        put(f"{side}ANK", ankle_x, np.full(n, _ANKLE_HEIGHT), z * 0.12)
        put(f"{side}HEE", ankle_x - 0.06, np.full(n, 0.04), z * 0.11)
        put(f"{side}TOE", ankle_x + 0.16, np.full(n, 0.03), z * 0.13)
    nx, ny = _sag(phi, 0.0, _TRUNK)
    neck_x, neck_y = pel_x + nx, pel_y + ny
    put("C7", *(_add(_sag(phi, -0.06, 0.0), neck_x, neck_y)), np.zeros(n))
    put("CLAV", *(_add(_sag(phi, 0.07, -0.06), neck_x, neck_y)), np.zeros(n))
    for side, z in (("L", -1.0), ("R", 1.0)):
        put(f"{side}FHD", *(_add(_sag(phi, 0.09, 0.17), neck_x, neck_y)), z * 0.06)
        put(f"{side}BHD", *(_add(_sag(phi, -0.08, 0.15), neck_x, neck_y)), z * 0.06)
        sx, sy = _add(_sag(phi, 0.0, -0.03), neck_x, neck_y)
        put(f"{side}SHO", sx, sy, z * 0.19)
        alpha, beta = (alpha_r, beta_r) if side == "R" else (alpha_l, beta_l)
        ex, ey = _add(_sag(phi, _UPPER_ARM * np.sin(alpha), -_UPPER_ARM * np.cos(alpha)), sx, sy)
        put(f"{side}ELB", ex, ey, z * 0.21)
        wx, wy = _add(_sag(phi, _FOREARM * np.sin(alpha + beta), -_FOREARM * np.cos(alpha + beta)),
                      ex, ey)
        put(f"{side}WRA", wx, wy, z * (0.20 - 0.08 * raise_ if side == "R" else 0.2))
    phases = {"stand_up": [0, int(round(5.0 * rate))], "raise_right_hand": [int(round(5.0 * rate)), n]}
    return Motion(pts, list(DEMO_LABELS), rate=rate, units="m", up_axis="+Y",
                  metadata={"source": "factorcap.synth.demo_motion", "phases": phases})


def _add(offset, x, y):
    return offset[0] + x, offset[1] + y


def _swing(base, length, angle):
    """Points ``length`` from ``base`` (T, 3) along ``angle`` from straight down, in the X-Y plane."""
    return base + length * np.stack([np.sin(angle), -np.cos(angle), np.zeros_like(angle)], axis=1)


def walk_motion(rate: float = 60.0, duration: float = 4.0, cycle: float = 1.1, speed: float = 1.3,
                start: float = 0.0, phase: float = 0.0) -> Motion:
    """A straight walk along +X: legs and arms swinging with a gait cycle of ``cycle`` s.

    With ``start`` 0 the walk is exactly periodic (one cycle later is the same pose one stride on);
    ``start`` > 0 begins from standing, the speed and the swing rising smoothly over ``start`` s.

    Returns
    -------
    Motion
        ``points`` of shape (round(rate * duration), 16, 3) in m, +Y up, walking along +X, left +Z.
    """
    t = np.arange(int(round(duration * rate))) / rate
    u = np.clip(t / start, 0.0, 1.0) if start > 0 else np.ones_like(t)
    ramp = u * u * (3 - 2 * u)
    travelled = np.cumsum(ramp) / rate  # s walked at full speed
    ph = 2 * np.pi * travelled / cycle + phase
    pelvis = np.stack([speed * (travelled - travelled[-1] / 2), 0.95 + 0.02 * ramp * np.cos(2 * ph),
                       np.zeros_like(t)], axis=1)
    pts = {"Neck": pelvis + [0.0, 0.55, 0.0], "Head": pelvis + [0.0, 0.72, 0.0]}
    for side, s in (("L", 1.0), ("R", -1.0)):
        p = ph + (0.0 if s > 0 else np.pi)
        thigh, knee = 0.45 * ramp * np.sin(p), 0.35 * ramp * np.clip(np.sin(p + 0.6), 0, None)
        hip = pelvis + [0.0, 0.0, 0.1 * s]
        pts[side + "Hip"] = hip
        pts[side + "Knee"] = _swing(hip, 0.45, thigh)
        pts[side + "Ankle"] = _swing(pts[side + "Knee"], 0.43, thigh - knee)
        pts[side + "Toe"] = pts[side + "Ankle"] + [0.15, -0.05, 0.0]
        pts[side + "Shoulder"] = pelvis + [0.0, 0.5, 0.18 * s]
        arm = -0.35 * ramp * np.sin(p)
        pts[side + "Elbow"] = _swing(pts[side + "Shoulder"], 0.3, arm)
        pts[side + "Wrist"] = _swing(pts[side + "Elbow"], 0.27, arm + 0.3)
    labels = list(pts)
    return Motion(np.stack([pts[k] for k in labels], axis=1), labels, rate=rate, units="m",
                  up_axis="+Y", metadata={"source": "factorcap.synth.walk_motion"})


# --- virtual cameras ----------------------------------------------------------------------------
def _look_at(position, target, up, roll):
    """World-to-camera rotation with rows i (right), j (down), k (viewing), right-handed."""
    k = np.asarray(target, float) - np.asarray(position, float)
    k /= np.linalg.norm(k)
    down = -np.asarray(up, float)
    j = down - (down @ k) * k
    j /= np.linalg.norm(j)
    i = np.cross(j, k)
    c, s = np.cos(roll), np.sin(roll)
    i, j = c * i + s * j, -s * i + c * j
    return np.vstack([i, j, k])


def virtual_rig(n_cameras: int = 3, model: str = "weak-perspective", *, target=(0.0, 0.9, 0.0),
                distance=(3.0, 6.0), focal=(1000.0, 1500.0), image_size=(1920, 1080),
                spread_deg: float = 180.0, elevation_deg=(-5.0, 25.0), roll_deg: float = 3.0,
                min_distance: float = 0.0, seed=None) -> list:
    """Random fixed cameras around ``target`` looking at it (metres, +Y up).

    Parameters
    ----------
    n_cameras : int
    model : {"orthographic", "weak-perspective", "perspective"}
        ``orthographic``: one image scale for all cameras (the paper's Eq. 6); ``weak-perspective``:
        a scale ``focal / distance`` per camera; ``perspective``: pinhole cameras.
    target : array-like, shape (3,)
        Point the cameras look at (m).
    distance, focal : (float, float)
        Ranges (m, px) drawn uniformly per camera.
    image_size : (int, int)
        Width and height (px); the principal point is the image centre.
    spread_deg : float
        Azimuths are spread over this arc in front of the subject (+X), in random order with jitter.
    min_distance : float
        Cameras drawn closer than this to ``target`` are pushed back to it (m).
    seed : int or numpy Generator

    Returns
    -------
    list of AffineCamera or PinholeCamera
    """
    if model not in CAMERA_MODELS:
        raise FactorcapError(f"camera model must be one of {', '.join(CAMERA_MODELS)}, got {model!r}")
    if n_cameras < 1:
        raise FactorcapError("a rig needs at least one camera")
    rng = np.random.default_rng(seed)
    target = np.asarray(target, float)
    up = np.array([0.0, 1.0, 0.0])
    base = np.linspace(-spread_deg / 2, spread_deg / 2, n_cameras) if n_cameras > 1 else np.zeros(1)
    jitter = rng.uniform(-0.25, 0.25, n_cameras) * (spread_deg / max(n_cameras, 2))
    az = np.deg2rad(base + jitter + rng.uniform(-20, 20))
    w, h = image_size
    centre = np.array([w / 2.0, h / 2.0])
    common_scale = None
    cams = []
    for f in range(n_cameras):
        d = max(rng.uniform(*distance), min_distance)
        fl = rng.uniform(*focal)
        el = np.deg2rad(rng.uniform(*elevation_deg))
        direction = np.array([np.cos(el) * np.cos(az[f]), np.sin(el), np.cos(el) * np.sin(az[f])])
        pos = target + d * direction
        R = _look_at(pos, target, up, np.deg2rad(rng.uniform(-roll_deg, roll_deg)))
        name = f"cam{f + 1}"
        if model == "perspective":
            K = np.array([[fl, 0, centre[0]], [0, fl, centre[1]], [0, 0, 1.0]])
            cams.append(PinholeCamera(K, R, -R @ pos, None, name, (float(w), float(h))))
            continue
        s = fl / d
        if model == "orthographic":
            common_scale = s if common_scale is None else common_scale
            s = common_scale
        A = s * R[:2]
        cams.append(AffineCamera(A, centre - A @ target, name, (float(w), float(h))))
    return cams


def turned_rig(rig: list, offset_px) -> list:
    """Pinhole cameras turned about their centres so that what each saw at its principal point
    appears ``offset_px`` (x right, y down) from it: a subject off-centre in every image.

    Parameters
    ----------
    rig : list of PinholeCamera
    offset_px : (float, float)
        Where the old optical axis lands (px from the principal point); each camera turns by
        ``atan(offset / focal)`` about its own y axis, then its x axis.

    Returns
    -------
    list of PinholeCamera
    """
    out = []
    for cam in rig:
        a = np.arctan2(-float(offset_px[0]), cam.K[0, 0])
        b = np.arctan2(float(offset_px[1]), cam.K[1, 1])
        Ry = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])
        Rx = np.array([[1, 0, 0], [0, np.cos(b), np.sin(b)], [0, -np.sin(b), np.cos(b)]])
        R = Rx @ Ry @ cam.R
        out.append(PinholeCamera(cam.K, R, -R @ cam.center, cam.dist, cam.name, cam.size, cam.fisheye))
    return out


def project_motion(motion: Motion, rig: list, *, noise_px: float = 1.0, missing: float = 0.0,
                   gaps: float = 0.0, seed=None, offsets=None, rates=None) -> Tracks:
    """2-D tracks of ``motion`` seen by the cameras of ``rig``.

    Parameters
    ----------
    motion : Motion
        Converted to m and +Y up (the rig's frame) when its units are known.
    rig : list of cameras with ``project``
    noise_px : float
        Standard deviation of Gaussian pixel noise.
    missing : float
        Fraction of observations dropped independently at random (0 <= missing < 1).
    gaps : float
        Fraction of observations removed as occlusion gaps (runs of 0.1-0.5 s per camera and point).
    seed : int or numpy Generator
    offsets : array-like, shape (n_cameras,), optional
        Unsynchronised cameras: camera f's frame 0 shows the motion at ``offsets[f]`` seconds.
    rates : array-like, shape (n_cameras,), optional
        Camera f's frame rate over the motion's (1.001: 0.1 % faster); its frame k shows the motion
        at ``offsets[f] + k / (rates[f] * motion.rate)`` seconds. Instants outside the motion are NaN;
        the motion is interpolated between its frames (:func:`factorcap.capture.sync.sample_at`).

    Returns
    -------
    Tracks
        Shape (n_cameras, n_frames, n_points, 2); points outside the image or behind a camera are NaN.
    """
    if not (0 <= missing < 1) or not (0 <= gaps < 1):
        raise FactorcapError(f"missing and gaps must be fractions in [0, 1), got {missing}, {gaps}")
    rng = np.random.default_rng(seed)
    m = _metric_y_up(motion)
    xy = np.stack([cam.project(_camera_points(m, f, len(rig), offsets, rates))
                   for f, cam in enumerate(rig)])
    xy = xy + rng.normal(0.0, noise_px, xy.shape) if noise_px > 0 else xy
    sizes = np.array([cam.size if cam.size else (np.nan, np.nan) for cam in rig], float)
    for f, (w, h) in enumerate(sizes):
        if np.isfinite(w):
            out = (xy[f, ..., 0] < 0) | (xy[f, ..., 0] > w) | (xy[f, ..., 1] < 0) | (xy[f, ..., 1] > h)
            xy[f][out] = np.nan
    if missing > 0:
        xy[rng.random(xy.shape[:3]) < missing] = np.nan
    if gaps > 0:
        _add_gaps(xy, gaps, motion.rate, rng)
    return Tracks(xy, [cam.name for cam in rig], list(m.labels), rate=m.rate, image_sizes=sizes,
                  metadata={"source": "factorcap.synth.project_motion", "noise_px": noise_px,
                            "missing": missing, "gaps": gaps})


def _camera_points(m: Motion, f: int, n_cameras: int, offsets, rates) -> np.ndarray:
    """The motion's points at camera f's frame instants (the motion itself when synchronised)."""
    if offsets is None and rates is None:
        return m.points
    from .capture.sync import sample_at

    off = np.zeros(n_cameras) if offsets is None else np.asarray(offsets, dtype=np.float64)
    rat = np.ones(n_cameras) if rates is None else np.asarray(rates, dtype=np.float64)
    if off.shape != (n_cameras,) or rat.shape != (n_cameras,):
        raise FactorcapError(f"give one offset and one rate per camera ({n_cameras})")
    if not (np.isfinite(off).all() and np.isfinite(rat).all() and (rat > 0).all()):
        raise FactorcapError("camera offsets must be finite and rates positive")
    times = off[f] * m.rate + np.arange(m.n_frames) / rat[f]
    return sample_at(m.points, times)


def _add_gaps(xy, fraction, rate, rng):
    n_cam, n_frames, n_points, _ = xy.shape
    target = fraction * n_cam * n_frames * n_points
    removed = 0
    while removed < target:
        f, p = rng.integers(n_cam), rng.integers(n_points)
        length = max(1, int(rng.uniform(0.1, 0.5) * rate))
        start = rng.integers(0, max(1, n_frames - length))
        seg = xy[f, start:start + length, p]
        removed += int(np.isfinite(seg[:, 0]).sum())
        seg[:] = np.nan


def _metric_y_up(motion: Motion) -> Motion:
    m = motion
    if m.units not in ("m", "unknown"):
        m = m.to_units("m")
    if m.up_axis != "+Y":
        m = m.to_up_axis("+Y")
    return m


@dataclass
class Scene:
    """A ground-truth motion (m, +Y up), the rig that saw it and the tracks it produced."""

    truth: Motion
    rig: list
    tracks: Tracks
    info: dict = field(default_factory=dict)


def make_scene(motion: Motion, n_cameras: int = 3, model: str = "weak-perspective", *,
               noise_px: float = 1.0, missing: float = 0.0, gaps: float = 0.0, seed=None,
               offsets=None, rates=None, **rig_options) -> Scene:
    """A rig aimed at the centre of ``motion`` and the tracks it sees (see :func:`virtual_rig`).

    Cameras stand at the drawn distance from the centre of the motion, pushed back when needed to
    stay at least 1.5 m from every place the subject goes (a walk of 10 m needs cameras further away).
    ``offsets`` (s) and ``rates`` (ratios) make unsynchronised cameras (see :func:`project_motion`).
    """
    rng = np.random.default_rng(seed)
    truth = _metric_y_up(motion)
    flat = truth.points.reshape(-1, 3)
    flat = flat[np.isfinite(flat).all(axis=1)]
    centre = flat.mean(axis=0)
    reach = float(np.percentile(np.hypot(flat[:, 0] - centre[0], flat[:, 2] - centre[2]), 99.5))
    rig_options.setdefault("min_distance", reach + 1.5)
    rig = virtual_rig(n_cameras, model, target=centre, seed=rng, **rig_options)
    tracks = project_motion(truth, rig, noise_px=noise_px, missing=missing, gaps=gaps, seed=rng,
                            offsets=offsets, rates=rates)
    return Scene(truth, rig, tracks, {"model": model, "noise_px": noise_px, "missing": missing})
