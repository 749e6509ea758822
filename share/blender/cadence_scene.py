# Cadence's Blender scene builder, run by `cadence scene` (and `cadence dance --blend`):
#
#   blender -b --factory-startup --python-exit-code 3 --python cadence_scene.py -- SCENE.json
#
# SCENE.json (schema "cadence-blender-scene", version 1, written by src/cli/blend_scene.cpp) names the
# dance's BVH, the music, the .blend to write and what Cadence measured: the frame count and frame
# time, metres per BVH unit, the BVH's up and forward axes, the dance's bounding box over all frames
# (BVH units and axes) and one timeline marker per music beat (frame, name, kind). The script builds,
# from an empty scene:
#   - the dance, imported with Blender's own BVH importer (one armature and its action, Blender frame
#     1 + i = BVH frame i; the scene's fps and fps_base from the BVH's frame time, frames 1..N);
#   - a renderable stick character: one mesh of tapered bone shapes, each weighted to its bone and
#     deformed by an Armature modifier (an armature alone does not render);
#   - the music as a sound strip at frame 1 on channel 1, audio scrubbing on, playback synced to audio;
#   - the markers, a ground plane under the lowest point of the dance, a camera framing the dance's
#     whole bounding box from the front (the BVH's forward axis), a sun light and a world colour;
# and saves it to the given path. Prints "cadence-scene: ok ..." on success, or
# "cadence-scene: FAILED: <reason>" and exits 3. Needs Blender 3.0 or newer.
import json
import math
import sys

import bpy

MINIMUM_VERSION = (3, 0, 0)


class SceneError(Exception):
    pass


def fail(message):
    print("cadence-scene: FAILED: " + message)
    sys.stdout.flush()
    sys.exit(3)


def read_description():
    if "--" not in sys.argv or sys.argv.index("--") + 1 >= len(sys.argv):
        raise SceneError("usage: blender -b --python cadence_scene.py -- SCENE.json")
    path = sys.argv[sys.argv.index("--") + 1]
    with open(path, encoding="utf-8") as f:
        scene = json.load(f)
    if scene.get("schema") != "cadence-blender-scene" or scene.get("schema_version") != 1:
        raise SceneError("%s: not a cadence-blender-scene version 1 description" % path)
    return scene


def allow_obsolete_open_mode():
    # Blender 3.x's BVH importer opens files with mode 'rU'; Python 3.11 removed 'U' (an error there).
    # Give the importer's module an open() that drops the flag (a no-op where 'U' is gone or accepted).
    import builtins

    import io_anim_bvh.import_bvh as importer_module

    def open_without_u(file, mode="r", *args, **kwargs):
        return builtins.open(file, mode.replace("U", ""), *args, **kwargs)

    importer_module.open = open_without_u


def import_dance(desc):
    scene = bpy.context.scene
    result = bpy.ops.import_anim.bvh(
        filepath=desc["motion_path"], global_scale=desc["metres_per_file_unit"], frame_start=1,
        use_fps_scale=False, update_scene_fps=True, update_scene_duration=False,
        axis_forward=desc["axis_forward"], axis_up=desc["axis_up"], rotate_mode="NATIVE")
    if "FINISHED" not in result:
        raise SceneError("Blender's BVH importer did not finish on %s" % desc["motion_path"])
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    if len(armatures) != 1:
        raise SceneError("the BVH importer made %d armatures, expected 1" % len(armatures))
    arm = armatures[0]
    if arm.animation_data is None or arm.animation_data.action is None:
        raise SceneError("the BVH importer made no action")
    arm.show_in_front = True
    scene.frame_start = 1
    scene.frame_end = max(1, int(desc["frame_count"]))
    scene.frame_current = 1
    return arm


def make_material(name, rgba):
    mat = bpy.data.materials.new(name)
    mat.diffuse_color = rgba  # the viewport's and Workbench's colour
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = rgba
    return mat


def add_character_mesh(arm, height_m):
    # Per bone a tapered four-sided shape from head to tail (armature space), weighted 1 to that bone.
    from mathutils import Vector

    verts, faces, groups = [], [], []
    for bone in arm.data.bones:
        head, tail = bone.head_local, bone.tail_local
        axis = tail - head
        length = axis.length
        if length <= 0.0:
            continue
        radius = min(max(0.1 * length, 0.012 * height_m), 0.035 * height_m)
        side = axis.orthogonal().normalized() * radius
        other = axis.normalized().cross(side)
        ring_at = head + axis * 0.2
        base = len(verts)
        verts += [head, ring_at + side, ring_at + other, ring_at - side, ring_at - other, tail]
        for k in range(4):
            a, b = base + 1 + k, base + 1 + (k + 1) % 4
            faces += [(base, b, a), (a, b, base + 5)]
        groups.append((bone.name, list(range(base, base + 6))))
    mesh = bpy.data.meshes.new("dance_character")
    mesh.from_pydata([Vector(v) for v in verts], [], faces)
    mesh.update()
    obj = bpy.data.objects.new("dance_character", mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.parent = arm  # identity parent inverse: the mesh's coordinates are the armature's
    for name, indices in groups:
        obj.vertex_groups.new(name=name).add(indices, 1.0, "REPLACE")
    modifier = obj.modifiers.new("Armature", "ARMATURE")
    modifier.object = arm
    obj.data.materials.append(make_material("dance_character", (0.9, 0.45, 0.15, 1.0)))
    return obj


def world_bounds(desc):
    # The dance's bounding box (BVH units, BVH axes) through the importer's scale and axis change (the
    # importer bakes both into the armature, whose object transform stays the identity).
    from bpy_extras.io_utils import axis_conversion
    from mathutils import Vector

    to_blender = axis_conversion(from_forward=desc["axis_forward"], from_up=desc["axis_up"])
    lo, hi = desc["bounds_min_file_units"], desc["bounds_max_file_units"]
    s = desc["metres_per_file_unit"]
    corners = [to_blender @ (s * Vector((x, y, z))) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
               for z in (lo[2], hi[2])]
    return (Vector([min(c[i] for c in corners) for i in range(3)]),
            Vector([max(c[i] for c in corners) for i in range(3)]))


def add_ground(lo, hi, height_m):
    margin = max(1.0, 0.75 * height_m)
    x0, x1, y0, y1, z = lo.x - margin, hi.x + margin, lo.y - margin, hi.y + margin, lo.z
    mesh = bpy.data.meshes.new("ground")
    mesh.from_pydata([(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)], [], [(0, 1, 2, 3)])
    mesh.update()
    obj = bpy.data.objects.new("ground", mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.data.materials.append(make_material("ground", (0.55, 0.57, 0.6, 1.0)))
    return obj


def add_camera(scene, lo, hi):
    # From the front (Blender's -Y after the axis change), 12 degrees above the centre of the box, at
    # the distance where every corner of the box lies inside 90 % of the frame.
    from mathutils import Vector

    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1280, 720, 100
    data = bpy.data.cameras.new("camera")
    data.lens = 35.0
    data.sensor_fit = "HORIZONTAL"
    tan_h = 0.5 * data.sensor_width / data.lens
    tan_v = tan_h * scene.render.resolution_y / scene.render.resolution_x
    centre = (lo + hi) * 0.5
    elevation = math.radians(12.0)
    back = Vector((0.0, -math.cos(elevation), math.sin(elevation)))  # from the centre towards the camera
    forward = -back
    right = forward.cross(Vector((0.0, 0.0, 1.0))).normalized()
    up = right.cross(forward)
    distance = 0.0
    for x in (lo.x, hi.x):
        for y in (lo.y, hi.y):
            for z in (lo.z, hi.z):
                q = Vector((x, y, z)) - centre
                depth = q.dot(forward)
                distance = max(distance, abs(q.dot(right)) / (0.9 * tan_h) - depth,
                               abs(q.dot(up)) / (0.9 * tan_v) - depth)
    distance = max(distance, 1.0)
    obj = bpy.data.objects.new("camera", data)
    scene.collection.objects.link(obj)
    obj.location = centre + back * distance
    obj.rotation_euler = forward.to_track_quat("-Z", "Y").to_euler()
    data.clip_start = 0.05
    data.clip_end = max(100.0, 4.0 * distance)
    scene.camera = obj
    return obj


def add_light_and_world(scene):
    data = bpy.data.lights.new("sun", "SUN")
    data.energy = 3.0
    obj = bpy.data.objects.new("sun", data)
    scene.collection.objects.link(obj)
    obj.rotation_euler = (math.radians(50.0), 0.0, math.radians(30.0))
    world = bpy.data.worlds.new("world")
    world.color = (0.05, 0.055, 0.065)
    scene.world = world
    scene.display.shading.color_type = "MATERIAL"  # Workbench draws the materials' colours


def add_music(scene, desc):
    editor = scene.sequence_editor_create()
    strips = editor.strips if hasattr(editor, "strips") else editor.sequences  # strips: Blender 4.4 on
    strip = strips.new_sound("music", desc["music_path"], 1, 1)
    scene.use_audio_scrub = True
    scene.sync_mode = "AUDIO_SYNC"
    return strip


def add_markers(scene, desc):
    for marker in desc["markers"]:
        scene.timeline_markers.new(marker["name"], frame=int(marker["frame"]))
    # The kinds, in marker order, for scripts (markers carry only a name and a frame).
    scene["cadence_marker_kinds"] = [m["kind"] for m in desc["markers"]]


def main():
    if tuple(bpy.app.version) < MINIMUM_VERSION:
        fail("Blender %s is too old: the Cadence scene needs Blender %d.%d or newer"
             % (bpy.app.version_string, MINIMUM_VERSION[0], MINIMUM_VERSION[1]))
    try:
        desc = read_description()
        bpy.ops.wm.read_factory_settings(use_empty=True)
        allow_obsolete_open_mode()
        scene = bpy.context.scene
        scene.name = "cadence"
        arm = import_dance(desc)
        lo, hi = world_bounds(desc)
        height_m = max(1e-3, desc["character_height_m"])
        add_character_mesh(arm, height_m)
        add_ground(lo, hi, height_m)
        add_camera(scene, lo, hi)
        add_light_and_world(scene)
        add_music(scene, desc)
        add_markers(scene, desc)
        result = bpy.ops.wm.save_as_mainfile(filepath=desc["output_path"], check_existing=False, compress=True)
        if "FINISHED" not in result:
            raise SceneError("could not save %s" % desc["output_path"])
    except SceneError as e:
        fail(str(e))
    except Exception as e:  # an unexpected Blender or file error: report it on the one failure line
        fail("%s: %s" % (type(e).__name__, e))
    print("cadence-scene: ok %d bones, frames 1-%d at %.6g fps, %d markers"
          % (len(arm.data.bones), scene.frame_end, scene.render.fps / scene.render.fps_base,
             len(scene.timeline_markers)))


main()
