// Rotation conversions: axis-angle <-> quaternion <-> matrix <-> Euler (the six BVH
// channel orders), and the fitting helpers that rest-pose alignment uses.
// Conventions: right-handed, column vectors, angles in radians. An axis-angle vector is
// axis * angle with angle in [0, pi].
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace dancelm {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

Mat3 axis_angle_to_matrix(const Vec3& axis_angle);
Vec3 matrix_to_axis_angle(const Mat3& rotation);
Quat axis_angle_to_quat(const Vec3& axis_angle);
// Returns the vector with angle in [0, pi] (the quaternion's sign does not matter).
Vec3 quat_to_axis_angle(const Quat& q);

// `order` names the axes in the order a BVH CHANNELS line lists them, e.g. "ZXY"; the
// rotation is R = R_order[0](angles[0]) * R_order[1](angles[1]) * R_order[2](angles[2]),
// which is how BVH applies its channels. Throws dancelm::Error for an invalid order.
Mat3 euler_to_matrix(const Vec3& angles, const std::string& order);
// Inverse of euler_to_matrix; at gimbal lock the last angle is set to 0.
Vec3 matrix_to_euler(const Mat3& rotation, const std::string& order);
bool is_valid_euler_order(const std::string& order);

Mat3 rotation_about_y(double angle);
// Geodesic angle between two rotations, radians in [0, pi].
double rotation_angle_between(const Mat3& a, const Mat3& b);

// The smallest rotation taking direction `from` onto direction `to` (both non-zero).
Mat3 minimal_rotation(const Vec3& from, const Vec3& to);
// The rotation R minimising sum |R from_i - to_i|^2 over unit directions (Kabsch).
// With one pair it is minimal_rotation; with none it is the identity.
Mat3 best_fit_rotation(const std::vector<Vec3>& from, const std::vector<Vec3>& to);

// Swing-twist split about the vertical (Y) axis: rotation = rotation_about_y(heading) * tilt,
// where tilt's axis is horizontal. heading is in (-pi, pi].
void split_heading(const Mat3& rotation, double* heading, Mat3* tilt);
// Wraps an angle into (-pi, pi].
double wrap_angle(double angle);

}  // namespace dancelm
