# Run by Blender on a .blend written by `cadence scene`:
#   blender -b SCENE.blend --python-exit-code 3 --python check_scene.py -- INSPECT.json ANALYSIS.json MUSIC [PLAN.json]
#
# Checks the scene against what Cadence reports independently of it: INSPECT.json (`cadence inspect
# --json` of the dance), ANALYSIS.json (`cadence analyze --json` of the music) and the plan:
#   - one armature whose action has one key per BVH frame on every curve, on frames 1..N;
#   - scene fps (fps / fps_base) = 1 / frame time, frame range 1..N;
#   - one sound strip: the music file, starting at frame 1; audio scrubbing on;
#   - one timeline marker per music beat, each within half a frame of its beat, named bar.beat;
#     as many "N.1" markers as downbeats, a kind stored per marker; every plan segment's clip named;
#   - at the first, middle and last frame every bone lies inside the camera's view;
#   - one Workbench render of the middle frame is not empty: the character's colour covers some pixels.
# Prints "blender-scene: ok ..." or "blender-scene: FAILED: ..." and exits 3.
import json
import math
import os
import re
import sys
import tempfile

import bpy
from bpy_extras.object_utils import world_to_camera_view


def fail(message):
    print("blender-scene: FAILED: " + message)
    sys.exit(3)


args = sys.argv[sys.argv.index("--") + 1:]
with open(args[0]) as f:
    info = json.load(f)
with open(args[1]) as f:
    analysis = json.load(f)
music = args[2]
plan = None
if len(args) > 3:
    with open(args[3]) as f:
        plan = json.load(f)

scene = bpy.context.scene
frames = info["frame_count"]
frame_time_s = info["frame_time_s"]

# The dance.
armatures = [o for o in scene.objects if o.type == "ARMATURE"]
if len(armatures) != 1:
    fail("expected one armature, found %d" % len(armatures))
arm = armatures[0]
if len(arm.data.bones) != info["joint_count"]:
    fail("%d bones for %d joints" % (len(arm.data.bones), info["joint_count"]))
action = arm.animation_data.action if arm.animation_data else None
if action is None:
    fail("the armature has no action")
first, last = action.frame_range
keys = {len(fc.keyframe_points) for fc in action.fcurves}
if keys != {frames} or round(first) != 1 or round(last) != frames:
    fail("action keys %s over frames %g..%g; the dance has %d frames" % (sorted(keys), first, last, frames))

# Frame rate and range.
fps = scene.render.fps / scene.render.fps_base
if abs(fps * frame_time_s - 1.0) > 1e-6:
    fail("scene fps %.9g, the dance's %.9g" % (fps, 1.0 / frame_time_s))
if scene.frame_start != 1 or scene.frame_end != frames:
    fail("frame range %d..%d, expected 1..%d" % (scene.frame_start, scene.frame_end, frames))

# The music.
strips = [s for s in scene.sequence_editor.sequences_all if s.type == "SOUND"] if scene.sequence_editor else []
if len(strips) != 1:
    fail("expected one sound strip, found %d" % len(strips))
strip = strips[0]
strip_file = os.path.realpath(bpy.path.abspath(strip.sound.filepath))
if strip_file != os.path.realpath(music):
    fail("the sound strip plays %s, not %s" % (strip_file, music))
if strip.frame_start != 1:
    fail("the sound strip starts at frame %g, not 1" % strip.frame_start)
if not scene.use_audio_scrub:
    fail("audio scrubbing is off")

# The markers: one per beat, within half a frame, named bar.beat.
beats = analysis["beat_times_s"]
markers = sorted(scene.timeline_markers, key=lambda m: m.frame)
if len(markers) != len(beats):
    fail("%d markers for %d music beats" % (len(markers), len(beats)))
worst = 0.0
for marker, beat in zip(markers, beats):
    if not re.match(r"^-?[0-9]+(\.[0-9]+)?( .+)?$", marker.name):
        fail("marker %r at frame %d is not named bar.beat" % (marker.name, marker.frame))
    worst = max(worst, abs((marker.frame - 1) * frame_time_s - beat))
if worst > 0.5 * frame_time_s + 1e-9:
    fail("a marker is %.4f s from its beat (half a frame: %.4f s)" % (worst, 0.5 * frame_time_s))
kinds = list(scene.get("cadence_marker_kinds", []))
bar_starts = sum(1 for m in markers if re.match(r"^-?[0-9]+\.1( |$)", m.name))
downbeats = analysis["downbeat_times_s"]
if analysis["beats_per_bar"] > 0 and bar_starts != len(downbeats):
    fail("%d markers named N.1 for %d downbeats" % (bar_starts, len(downbeats)))
if len(kinds) != len(markers):
    fail("%d marker kinds stored for %d markers" % (len(kinds), len(markers)))
if plan is not None:
    named = " ".join(m.name for m in markers)
    for segment in plan["segments"]:
        if (" " + segment["clip"]) not in named:
            fail("no marker names the segment clip %s" % segment["clip"])
    if "segment" not in kinds:
        fail("no marker has the segment kind")

# The camera sees every bone at the first, middle and last frame.
camera = scene.camera
if camera is None:
    fail("the scene has no camera")
for frame in (1, (1 + frames) // 2, frames):
    scene.frame_set(frame)
    for bone in arm.pose.bones:
        for point in (bone.head, bone.tail):
            p = world_to_camera_view(scene, camera, arm.matrix_world @ point)
            if not (0.0 <= p.x <= 1.0 and 0.0 <= p.y <= 1.0 and p.z > 0.0):
                fail("bone %s is outside the camera's view at frame %d (%.2f, %.2f, %.2f)"
                     % (bone.name, frame, p.x, p.y, p.z))
if not any(o.type == "MESH" and "ground" in o.name for o in scene.objects):
    fail("no ground plane")

# One Workbench frame, small: the character's (orange) colour must cover some pixels.
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_percentage = 50
scene.frame_set((1 + frames) // 2)
out = os.path.join(tempfile.mkdtemp(), "frame.png")
scene.render.filepath = out
scene.render.image_settings.file_format = "PNG"
bpy.ops.render.render(write_still=True)
image = bpy.data.images.load(out)
px = list(image.pixels)
count = len(px) // 4
orange = sum(1 for i in range(count) if px[4 * i] > px[4 * i + 2] + 0.15 and px[4 * i] > 0.2)
corner = px[0:3]
differ = sum(1 for i in range(count) if max(abs(px[4 * i + c] - corner[c]) for c in range(3)) > 0.05)
if orange < 0.0004 * count or differ < 0.02 * count:
    fail("the render is nearly empty: %d character pixels, %d non-background pixels of %d"
         % (orange, differ, count))
print("blender-scene: ok: %d bones, frames 1-%d at %.6g fps, %d markers (worst %.4f s from its beat), "
      "render %d of %d pixels the character's" % (len(arm.data.bones), frames, fps, len(markers), worst, orange, count))
