# Run by Blender: blender -b --factory-startup --python-exit-code 3 --python import_bvh.py -- FILE.bvh
#
# Imports FILE.bvh with Blender's own BVH importer (File > Import > Motion Capture) and checks it against
# the file, parsed here independently of Cadence: one bone per joint (End Sites are bone tails), one
# Blender frame per BVH frame over the whole clip, and the root's world position at several frames equal
# to the file's root position channels (mapped by the importer's default axes: BVH Y up, -Z
# forward -> Blender Z up, i.e. (x, y, z) -> (x, -z, y)). Prints "blender-import: ok ..." or exits 3.
import sys

import bpy


def fail(message):
    print("blender-import: FAILED: " + message)
    sys.exit(3)


path = sys.argv[sys.argv.index("--") + 1]

# The file, independently: joint names, the root's OFFSET and channels, the frames.
joints, root_channels, frames, values = [], None, None, []
with open(path) as f:
    lines = f.read().splitlines()
in_motion = False
for line in lines:
    words = line.split()
    if not words:
        continue
    if in_motion:
        if words[0] == "Frames:":
            frames = int(words[1])
        elif words[0] == "Frame":
            continue
        else:
            values.append([float(w) for w in words])
        continue
    if words[0] in ("ROOT", "JOINT"):
        joints.append(" ".join(words[1:]))
    elif words[0] == "CHANNELS" and root_channels is None:
        root_channels = words[2:]
    elif words[0] == "MOTION":
        in_motion = True
if frames is None or len(values) != frames:
    fail("%s: the file has %s frame lines for Frames: %s" % (path, len(values), frames))

# Debian's Blender 3.4 runs on Python 3.11, where the importer's open(path, 'rU') is an error ('U' was
# removed in Python 3.11); give the importer's module an open() that drops the obsolete flag.
import builtins

import io_anim_bvh.import_bvh as importer_module


def _open(file, mode="r", *args, **kwargs):
    return builtins.open(file, mode.replace("U", ""), *args, **kwargs)


importer_module.open = _open

bpy.ops.import_anim.bvh(filepath=path, update_scene_duration=True, use_fps_scale=False)
armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
if len(armatures) != 1:
    fail("expected one armature, got %d" % len(armatures))
arm = armatures[0]
bones = [b.name for b in arm.data.bones]
if len(bones) != len(joints):
    fail("%d bones for %d joints" % (len(bones), len(joints)))
scene = bpy.context.scene
action = arm.animation_data.action if arm.animation_data else None
if action is None:
    fail("no action was imported")
# One key per BVH frame on every curve, on consecutive Blender frames from frame_start.
first, last = action.frame_range
imported_frames = int(round(last - first)) + 1
key_counts = {len(fc.keyframe_points) for fc in action.fcurves}
if key_counts != {frames} or imported_frames != frames:
    fail("the action holds %s keyframes per curve over %d frames (%g..%g), the file %d frames"
         % (sorted(key_counts), imported_frames, first, last, frames))
# The importer extends the scene to frame_start + frames (its own convention, one frame past the last key).
if scene.frame_end < last:
    fail("the scene ends at frame %d, before the last key %g" % (scene.frame_end, last))

# The root's world position, as Blender evaluates it, against the file.
pos_index = {c[0].lower(): i for i, c in enumerate(root_channels) if c.lower().endswith("position")}
if len(pos_index) == 3:
    root_bone = arm.pose.bones[bones[0]]
    worst = 0.0
    for k in sorted({0, frames // 3, frames // 2, frames - 1}):
        scene.frame_set(int(round(first)) + k)
        head = arm.matrix_world @ root_bone.head
        # Position channels replace the root's OFFSET (as our reader and the importer both treat them).
        bvh = [values[k][pos_index[a]] for a in "xyz"]
        expected = (bvh[0], -bvh[2], bvh[1])
        worst = max(worst, max(abs(head[i] - expected[i]) for i in range(3)))
    scale = max(1.0, max(abs(v[pos_index["y"]]) for v in values))
    if worst > 1e-3 * scale:
        fail("root position differs from the file by %g (scale %g)" % (worst, scale))
    print("blender-import: root position matches the file within %.3g" % worst)
print("blender-import: ok %s: %d bones, %d frames, %d keyframes per curve" % (path, len(bones), imported_frames, frames))
