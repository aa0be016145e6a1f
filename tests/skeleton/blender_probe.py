"""Run inside Blender (``blender -b --python blender_probe.py -- IN.bvh IN.glb OUT.json FRAMES [PNG]``).

Imports a BVH (Blender's own importer, scale 1, BVH +Y up to Blender +Z up) and a glTF binary
(Blender's glTF importer), and reports, for the 0-based motion frames given (comma-separated), the
world position of every BVH bone's head, of every glTF node and of every vertex of its mesh,
and the pose of every glTF camera, in the files' own axes (+Y up); optionally renders the scene to a PNG, from a camera of its
own and through each glTF camera (PNG_<camera>.png):
Blender's (x, y, z) is mapped back by (x, z, -y).
"""

import json
import sys

import bpy
from mathutils import Vector

argv = sys.argv[sys.argv.index("--") + 1:]
bvh_path, glb_path, out_path, frames = argv[0], argv[1], argv[2], [int(f) for f in argv[3].split(",")]
png = argv[4] if len(argv) > 4 else None

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene


def back(v):
    return [v.x, v.z, -v.y]


def _open_without_u(file, mode="r", *args, **kwargs):
    return open(file, mode.replace("U", ""), *args, **kwargs)


# Debian's Blender 3.4 runs on Python 3.11, which no longer accepts the importer's open(..., 'rU')
import io_anim_bvh.import_bvh as _import_bvh  # noqa: E402

_import_bvh.open = _open_without_u
# ... and its glTF importer still uses numpy aliases removed in numpy 1.24 (Debian 12's numpy)
import numpy  # noqa: E402

for _alias, _type in (("bool", bool), ("int", int), ("float", float), ("object", object)):
    if not hasattr(numpy, _alias):
        setattr(numpy, _alias, _type)

result = {"bvh": {}, "glb": {}}
bpy.ops.import_anim.bvh(filepath=bvh_path, global_scale=1.0, frame_start=1, use_fps_scale=False,
                        update_scene_fps=True, update_scene_duration=True, rotate_mode="NATIVE",
                        axis_forward="-Z", axis_up="Y")
arm = [o for o in scene.objects if o.type == "ARMATURE"][0]
result["fps"] = scene.render.fps / scene.render.fps_base
for f in frames:
    scene.frame_set(f + 1)
    result["bvh"][str(f)] = {pb.name: back(arm.matrix_world @ pb.head) for pb in arm.pose.bones}
bvh_objects = set(scene.objects)

bpy.ops.import_scene.gltf(filepath=glb_path)
nodes = [o for o in scene.objects if o not in bvh_objects]
for f in frames:
    # the glTF importer keys time t at frame t * fps, from frame 0
    scene.frame_set(f)
    result["glb"][str(f)] = {o.name: back(o.matrix_world.translation) for o in nodes}
    result.setdefault("meshes", {})[str(f)] = {
        o.name: [back(o.matrix_world @ v.co) for v in o.data.vertices] for o in nodes
        if o.type == "MESH"}
result["frame_start"] = scene.frame_start
# the glTF cameras: position, viewing direction (-Z) and image up (+Y) in the file's axes
result["cameras"] = {
    o.name: {"type": o.data.type, "position": back(o.matrix_world.translation),
             "look": back(o.matrix_world.to_3x3() @ Vector((0.0, 0.0, -1.0))),
             "up": back(o.matrix_world.to_3x3() @ Vector((0.0, 1.0, 0.0))),
             "angle_y": o.data.angle_y if o.data.type == "PERSP" else None}
    for o in nodes if o.type == "CAMERA"}
nodes = [o for o in nodes if o.type != "CAMERA"]

if png:
    scene.frame_set(frames[-1] + 1)
    cam_data = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    pts = [o.matrix_world.translation for o in nodes]
    centre = sum(pts, Vector()) / len(pts)
    cam.location = centre + Vector((2.6, -3.6, 0.8)) * max(1.0, max((p - centre).length for p in pts))
    direction = centre - cam.location
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    light = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    light.rotation_euler = (0.6, 0.2, 0.4)
    scene.collection.objects.link(light)
    arm.hide_render = True
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 480, 640
    scene.render.filepath = png
    bpy.ops.render.render(write_still=True)
    result["png"] = png
    # and through each glTF camera of the file (image size of a 1920 x 1080 camera, scaled down)
    result["camera_png"] = {}
    for o in [o for o in scene.objects if o.type == "CAMERA" and o is not cam]:
        scene.camera = o
        scene.render.resolution_x, scene.render.resolution_y = 480, 270
        path = png.replace(".png", f"_{o.name}.png")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        result["camera_png"][o.name] = path

with open(out_path, "w") as fh:
    json.dump(result, fh)
