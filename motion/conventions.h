// Conventions of cadence::motion, pinned by tests/motion/test_fk.cpp.
//
// - Units: positions and offsets in the file's own length unit (CMU: inches-ish; refits: metres).
//   Rotation channels are DEGREES in BVH files and RADIANS in memory (Motion::channels).
// - Euler order: a joint's rotation channels are applied in the order listed in the file, as
//   intrinsic rotations: "Zrotation Xrotation Yrotation" means R = Rz(z) * Rx(x) * Ry(y).
// - Column vectors: a point p in the joint's frame maps to the parent frame as R * p + t, where
//   t = OFFSET, or the joint's position channels when it has them (replacing OFFSET, as Blender does).
// - World transform of joint j: W_j = W_parent(j) * [R_j | t_j]. The root's parent is the identity.
// - Quaternions: Eigen::Quaterniond (w, x, y, z), unit norm, same rotation as the matrix above.
// - Frames: frame i sits at time i * frame_time_s; a clip of N frames lasts (N - 1) * frame_time_s.
// - Up axis: not fixed by BVH; guess_up_axis() in motion/skeleton.h reads it off the rest pose.
#pragma once
