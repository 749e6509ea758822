// Euler angles <-> rotations for the BVH channel orders (see motion/conventions.h: intrinsic, in the
// order listed, column vectors, radians in memory).
#pragma once

#include <array>

#include <Eigen/Geometry>

#include "motion/skeleton.h"

namespace cadence::motion {

// The axes (0 = X, 1 = Y, 2 = Z) of a joint's three rotation channels in file order, e.g. ZXY = {2,0,1}.
using EulerOrder = std::array<int, 3>;

// Rotation R = R_a0(angles[0]) * R_a1(angles[1]) * R_a2(angles[2]), angles in radians, file order.
Eigen::Matrix3d euler_to_matrix(const EulerOrder& order, const Eigen::Vector3d& angles_rad);
Eigen::Quaterniond euler_to_quaternion(const EulerOrder& order, const Eigen::Vector3d& angles_rad);

// Inverse of euler_to_matrix for any of the six orders (Tait-Bryan); angles in file order, radians.
// At gimbal lock the first angle takes the whole free rotation.
Eigen::Vector3d matrix_to_euler(const EulerOrder& order, const Eigen::Matrix3d& rotation);
Eigen::Vector3d quaternion_to_euler(const EulerOrder& order, const Eigen::Quaterniond& rotation);

// `angle` plus the multiple of 2 pi that brings it nearest `reference` (radians).
double wrap_angle_near(double angle, double reference);

// Of the two Tait-Bryan solutions (a, b, c) and (a + pi, pi - b, c + pi) that give the rotation of
// `angles`, each angle wrapped near `reference`, the one closer to it (file order, radians). Keeps
// channels continuous when a rotation is written back frame by frame.
Eigen::Vector3d nearest_equivalent_euler(const Eigen::Vector3d& angles, const Eigen::Vector3d& reference);

// The Euler angles of `rotation` nearest `reference`: nearest_equivalent_euler of matrix_to_euler.
Eigen::Vector3d nearest_euler(const EulerOrder& order, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& reference);

// The rotation order of joint j (identity order {2,1,0} with zero angles if it has no rotation
// channels); rotation_columns gives the frame-row columns of its three rotation channels (-1 if absent).
EulerOrder joint_euler_order(const Skeleton& skeleton, int joint);
std::array<int, 3> rotation_columns(const Skeleton& skeleton, int joint);
std::array<int, 3> position_columns(const Skeleton& skeleton, int joint);  // X, Y, Z columns or -1

}  // namespace cadence::motion
