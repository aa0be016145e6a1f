"""Headless rendering of the body solids to a still (PNG) or a video (MP4, GIF).

The drawing is the viewer's (:mod:`factorcap.view.html`): the closed solids of
:mod:`factorcap.body.model`, back faces culled, flat-shaded faces sorted back to front,
markers on top, a floor grid, seen by a perspective camera orbiting the subject. It uses matplotlib's
Agg canvas directly (one figure, collections updated per frame; no pyplot, no display) and
imageio-ffmpeg for MP4. Both are imported only when a render is asked for.

Camera convention: ``azimuth`` is the angle in degrees about the up axis (+Z after
:func:`factorcap.view.scene.prepare_scene`) of the eye around the subject, measured from +X toward
+Y; None places the eye 35 degrees off the body's front. ``elevation`` is the eye's angle above the
floor in degrees.
"""

from __future__ import annotations

import colorsys
import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import atomic_path
from ..motion import Motion
from .scene import HUES, grid_step, prepare_scene

__all__ = ["render", "render_frames", "render_filmstrip", "DEFAULT_MAX_RENDER_FRAMES"]

DEFAULT_MAX_RENDER_FRAMES = 20_000
_FOV = 0.6


def _hsl(h, s, l, a=1.0):
    r, g, b = colorsys.hls_to_rgb((h % 360) / 360.0, l, s)
    return (r, g, b, a)


class _Camera:
    """Perspective camera looking at ``target`` (same maths as the viewer's JavaScript)."""

    def __init__(self, target, dist, yaw, pitch, width, height):
        cp, sp, cy, sy = math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
        self.eye = np.asarray(target) + dist * np.array([cp * cy, cp * sy, sp])
        f = np.asarray(target) - self.eye
        self.f = f / np.linalg.norm(f)
        r = np.array([self.f[1], -self.f[0], 0.0])
        self.r = r / (np.linalg.norm(r) or 1.0)
        self.u = np.cross(self.r, self.f)
        self.focal = 0.5 * height / math.tan(_FOV / 2)
        self.cx, self.cy, self.near = width / 2, height / 2, 1e-3 * dist

    def project(self, p):
        """Screen x right, y UP (matplotlib pixels) and depth, for points (..., 3)."""
        v = p - self.eye
        d = v @ self.f
        with np.errstate(invalid="ignore", divide="ignore"):
            k = self.focal / d
        return self.cx + k * (v @ self.r), self.cy + k * (v @ self.u), d


def fit_distance(lo, hi, aspect: float, fov: float = _FOV) -> float:
    """Eye distance that frames the box ``lo``-``hi`` (+Z up) in a view of ``aspect`` = w / h.

    The horizontal half-extent must fit the horizontal field of view and the height (plus some of
    the depth, seen from slightly above) the vertical one; the viewer's JavaScript does the same.
    """
    d = np.asarray(hi, float) - np.asarray(lo, float)
    r_h = 0.5 * float(np.hypot(d[0], d[1]))
    r_v = 0.6 * float(d[2]) + 0.15 * r_h
    t = math.tan(fov / 2)
    return 1.15 * max(r_v / t, r_h / (t * aspect), 1e-6)


def _grid_lines(lo, hi, step, cam):
    pad = 2 * step
    xs = np.arange(math.floor((lo[0] - pad) / step), math.ceil((hi[0] + pad) / step) + 1) * step
    ys = np.arange(math.floor((lo[1] - pad) / step), math.ceil((hi[1] + pad) / step) + 1) * step
    segs = [((x, ys[0], 0.0), (x, ys[-1], 0.0)) for x in xs] + \
        [((xs[0], y, 0.0), (xs[-1], y, 0.0)) for y in ys]
    out = []
    for a, b in segs:
        (ax, ay, ad), (bx, by, bd) = cam.project(np.array(a)), cam.project(np.array(b))
        if ad > cam.near and bd > cam.near:
            out.append([(ax, ay), (bx, by)])
    return out


def _colour(hue, side, shade):
    """Fill and edge colours of a face: the viewer's (left: the motion's hue, right: +150 deg)."""
    h = hue if side != "R" else (hue + 150) % 360
    sat = 0.62 if side else 0.14
    return _hsl(h, sat, 0.28 + 0.48 * shade, 0.96), _hsl(h, sat, 0.18)


def _solid_faces(m, v, sx, sy, depth, cam, hue):
    """The visible faces of one motion's solids in one frame: (depth, polygon, fill, edge) each.

    Back faces are culled (normals turned outward from each solid's centre), faces are lit by a
    light from behind the viewer's left shoulder, as in the viewer's JavaScript.
    """
    light = -0.6 * cam.f + 0.6 * cam.u - 0.45 * cam.r
    light /= np.linalg.norm(light)
    out = []
    for seg in m.body.segments:
        idx = list(seg.vertices)
        if not np.isfinite(v[idx]).all() or (depth[idx] <= cam.near).any():
            continue
        centre = v[idx].mean(axis=0)
        for face in seg.faces:
            f = list(face)
            p = v[f]
            nxt = np.roll(p, -1, axis=0)
            normal = np.array([((p[:, 1] - nxt[:, 1]) * (p[:, 2] + nxt[:, 2])).sum(),
                               ((p[:, 2] - nxt[:, 2]) * (p[:, 0] + nxt[:, 0])).sum(),
                               ((p[:, 0] - nxt[:, 0]) * (p[:, 1] + nxt[:, 1])).sum()])
            nn = np.linalg.norm(normal)
            if nn == 0:
                continue
            normal /= nn
            mid = p.mean(axis=0)
            if normal @ (mid - centre) < 0:
                normal = -normal
            if normal @ (cam.eye - mid) <= 0:
                continue  # facing away
            fill, edge = _colour(hue, seg.side, max(0.0, float(normal @ light)))
            out.append((float(depth[f].mean()), np.column_stack([sx[f], sy[f]]), fill, edge))
    return out


def render_frames(motions, frames=None, azimuth=None, elevation: float = 12.0, size=(640, 480),
                  layout: str = "side", planes: bool = True, markers: bool = True,
                  grid: bool = True, step: int = 1, segments=None,
                  max_frames: int = DEFAULT_MAX_RENDER_FRAMES, caption: bool = True):
    """Draw frames and yield them as images.

    Parameters
    ----------
    motions : Motion or list of Motion
        Drawn together (side by side or overlaid); frame ``i`` of the first motion sets the time.
    frames : (int, int), optional
        Frame range ``start:stop`` of the first motion (stop exclusive); default all.
    azimuth, elevation : float, degrees
        Viewing angle (see the module docstring).
    size : (int, int)
        Width and height in pixels (made even for video codecs).
    step : int
        Draw every ``step``-th frame.
    max_frames : int
        Refuse (with an error saying how to narrow it) when more images would be drawn.

    Yields
    ------
    ndarray, shape (height, width, 3), uint8
    """
    motions = [motions] if isinstance(motions, Motion) else list(motions)
    if not motions:
        raise InputError("no motion to render")
    first = motions[0]
    a, b = (0, first.n_frames) if frames is None else (int(frames[0]), int(frames[1]))
    if not (0 <= a < b <= first.n_frames):
        raise InputError(f"frame range {a}:{b} is empty or outside 0:{first.n_frames}; "
                         "give --frames START:STOP")
    if step < 1:
        raise InputError(f"step must be >= 1, got {step}")
    count = len(range(a, b, step))
    if count > max_frames:
        raise InputError(f"{count} images requested (frames {a}:{b}, step {step}), more than the "
                         f"limit of {max_frames}; narrow it with --frames START:STOP or --step N")
    w, h = (int(size[0]) // 2 * 2, int(size[1]) // 2 * 2)
    if w < 16 or h < 16:
        raise InputError(f"image size must be at least 16x16 px, got {size[0]}x{size[1]}")
    scene = _sliced_scene(motions, a / first.rate, b / first.rate, segments)
    cam = _scene_camera(scene, layout, azimuth, elevation, w, h)
    canvas, art = _figure(scene, layout, cam, w, h, grid)
    hue_of = [HUES[i % len(HUES)] for i in range(len(scene.motions))]
    for fi in range(a, b, step):
        t = (fi - a) / first.rate
        verts, dot_xy, dot_c, segs = [], [], [], []
        for k, m in enumerate(scene.motions):
            v = m.placed(layout, min(int(t * m.rate + 1e-6), m.n_frames - 1))
            sx, sy, depth = cam.project(v)
            if planes:
                verts += _solid_faces(m, v, sx, sy, depth, cam, hue_of[k])
            for p, q in m.body.lines:
                if depth[p] > cam.near and depth[q] > cam.near and np.isfinite(sx[[p, q]]).all():
                    segs.append([(sx[p], sy[p]), (sx[q], sy[q])])
            n = m.body.n_points
            if markers or m.body.kind != "planes":
                ok = np.isfinite(sx[:n]) & (depth[:n] > cam.near)
                dot_xy.append(np.column_stack([sx[:n][ok], sy[:n][ok]]))
                dot_c += [_hsl(hue_of[k], 0.6, 0.25)] * int(ok.sum())
        verts.sort(key=lambda x: -x[0])
        polys, sticks, dots, text = art
        polys.set_verts([x[1] for x in verts])
        polys.set_facecolors([x[2] for x in verts])
        polys.set_edgecolors([x[3] for x in verts])
        sticks.set_segments(segs)
        sticks.set_color(_hsl(hue_of[0], 0.45, 0.30))
        dots.set_offsets(np.concatenate(dot_xy) if dot_xy else np.empty((0, 2)))
        dots.set_facecolors(dot_c if dot_c else [(0, 0, 0, 0)])
        dots.set_edgecolors("none")
        text.set_text(f"t {t:6.2f} s   frame {fi}" if caption else "")
        canvas.draw()
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _sliced_scene(motions, t0, t1, segments):
    """The scene of the motions cut to the times ``t0``-``t1`` (s) of the first one."""
    sliced = [m.frames(min(int(t0 * m.rate), m.n_frames - 1),
                       min(max(int(math.ceil(t1 * m.rate)), int(t0 * m.rate) + 1), m.n_frames))
              for m in motions]
    for s, m in zip(sliced, motions):
        s.metadata.setdefault("name", m.metadata.get("name", ""))
    return prepare_scene(sliced, max_frames=max(m.n_frames for m in sliced) + 1, segments=segments,
                         names=[str(m.metadata.get("name") or f"motion {i + 1}")
                                for i, m in enumerate(motions)])


def _scene_camera(scene, layout, azimuth, elevation, w, h) -> _Camera:
    """The eye that frames the scene (azimuth None: 35 degrees off the first body's front)."""
    lo, hi = scene.extent(layout)
    sm0 = scene.motions[0]
    if azimuth is None and layout == "side":
        yaw = -math.pi / 2 + 0.6  # side by side, every body faces -Y
    elif azimuth is None:
        fwd = sm0.body.facing(sm0.vertices[:200])
        yaw = math.atan2(fwd[1], fwd[0]) + 0.6
    else:
        yaw = math.radians(azimuth)
    return _Camera(0.5 * (lo + hi), fit_distance(lo, hi, w / h), yaw, math.radians(elevation), w, h)


def _figure(scene, layout, cam, w, h, grid):
    """A matplotlib Agg canvas with the floor grid; returns (canvas, (faces, sticks, dots, caption))."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.axis("off")
    fig.patch.set_facecolor("#eceff5")
    if grid:
        lo, hi = scene.extent(layout)
        ax.add_collection(LineCollection(_grid_lines(lo, hi, grid_step(scene.size), cam),
                                         colors=[(0.31, 0.35, 0.43, 0.35)], linewidths=0.8))
    polys = PolyCollection([], linewidths=0.6)
    ax.add_collection(polys)
    sticks = LineCollection([], linewidths=2.0)
    ax.add_collection(sticks)
    dots = ax.scatter([], [], s=6, zorder=3)
    text = ax.text(6, h - 16, "", fontsize=9, family="monospace", color="#334")
    return canvas, (polys, sticks, dots, text)


def render(motions, path, frames=None, azimuth=None, elevation: float = 12.0, size=(640, 480),
           fps=None, layout: str = "side", planes: bool = True, markers: bool = True,
           grid: bool = True, step=None, segments=None, progress=None,
           max_frames: int = DEFAULT_MAX_RENDER_FRAMES, caption: bool = True) -> int:
    """Render motions to ``path`` (.png still, .gif or .mp4 video), atomically.

    Parameters
    ----------
    motions, frames, azimuth, elevation, size, layout, planes, markers, grid, segments, max_frames
        As in :func:`render_frames`. For a PNG only the first frame of ``frames`` is drawn.
    fps : float, optional
        Frames per second of the video; default the motion's rate, thinned by ``step`` to at most
        60 fps (MP4) or 25 fps (GIF) so that the video plays in real time.
    step : int, optional
        Draw every ``step``-th frame (default from ``fps`` as above).
    progress : callable, optional
        Called with the number of images drawn so far (e.g. a tqdm update).

    Returns
    -------
    int
        Number of images drawn.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".png", ".gif", ".mp4"):
        raise InputError("output must end in .png, .gif or .mp4", path)
    motions = [motions] if isinstance(motions, Motion) else list(motions)
    if not motions:
        raise InputError("no motion to render")
    rate = motions[0].rate
    if ext == ".png":
        a = 0 if frames is None else int(frames[0])
        frames, step = (a, a + 1), 1
    limit = 60.0 if ext == ".mp4" else 25.0
    if step is None:
        step = max(1, math.ceil(rate / (fps or limit) - 1e-9))
    fps = fps or rate / step
    gen = render_frames(motions, frames=frames, azimuth=azimuth, elevation=elevation, size=size,
                        layout=layout, planes=planes, markers=markers, grid=grid, step=step,
                        segments=segments, max_frames=max_frames, caption=caption)
    import imageio.v2 as imageio

    n = 0
    with atomic_path(path) as tmp:
        if ext == ".png":
            imageio.imwrite(tmp, next(gen), format="png")
            n = 1
        elif ext == ".gif":
            with imageio.get_writer(tmp, format="GIF", mode="I", duration=1000.0 / fps,
                                    loop=0) as wr:
                for img in gen:
                    wr.append_data(img)
                    n += 1
                    if progress:
                        progress(n)
        else:
            with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264",
                                    pixelformat="yuv420p", macro_block_size=1,
                                    ffmpeg_log_level="error") as wr:
                for img in gen:
                    wr.append_data(img)
                    n += 1
                    if progress:
                        progress(n)
    return n


def render_filmstrip(motion: Motion, path, n_poses: int = 5, frames=None, size=(1280, 400),
                     azimuth=None, elevation: float = 12.0, markers: bool = False,
                     segments=None) -> int:
    """A still (PNG) of ``n_poses`` evenly spaced poses of one motion side by side, e.g. for a README.

    Parameters
    ----------
    motion : Motion
    n_poses : int
        Number of poses (>= 1), from the first to the last frame of ``frames``.
    frames : (int, int), optional
        Frame range ``start:stop``; default the whole motion.

    Returns
    -------
    int
        Number of poses drawn.

    Examples
    --------
    From the command line: ``factorcap render compound.c3d -o still.png --poses 6 --size 1400x420``.
    """
    if n_poses < 1:
        raise InputError(f"n_poses must be >= 1, got {n_poses}")
    a, b = (0, motion.n_frames) if frames is None else (int(frames[0]), int(frames[1]))
    if not (0 <= a < b <= motion.n_frames):
        raise InputError(f"frame range {a}:{b} is empty or outside 0:{motion.n_frames}")
    picks = np.unique(np.linspace(a, b - 1, n_poses).round().astype(int))
    azimuth = -75.0 if azimuth is None else azimuth  # nearly frontal: poses keep their size
    poses = []
    for k in picks:
        pose = motion.frames(int(k), int(k) + 1)
        pose.metadata["name"] = f"frame {k}"
        poses.append(pose)
    render(poses, path, size=size, azimuth=azimuth, elevation=elevation, markers=markers,
           segments=segments, caption=False)
    return len(poses)
