#include "motion/rotation.h"

#include <algorithm>
#include <cmath>

#include "base/error.h"

namespace dancelm {

namespace {
constexpr double kPi = 3.14159265358979323846;

Mat3 axis_rotation(char axis, double angle) {
  switch (axis) {
    case 'X':
      return Eigen::AngleAxisd(angle, Vec3::UnitX()).toRotationMatrix();
    case 'Y':
      return Eigen::AngleAxisd(angle, Vec3::UnitY()).toRotationMatrix();
    default:
      return Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix();
  }
}

int axis_index(char axis) { return axis - 'X'; }
}  // namespace

Quat axis_angle_to_quat(const Vec3& axis_angle) {
  const double angle = axis_angle.norm();
  if (angle < 1e-12) {
    // First-order: q = (1, v/2), exact enough below 1e-12 rad and free of 0/0.
    return Quat(1.0, 0.5 * axis_angle.x(), 0.5 * axis_angle.y(), 0.5 * axis_angle.z()).normalized();
  }
  return Quat(Eigen::AngleAxisd(angle, axis_angle / angle));
}

Vec3 quat_to_axis_angle(const Quat& q_in) {
  Quat q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // angle in [0, pi]
  const Vec3 v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;  // small angle: angle * axis ~ 2 * v
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

Mat3 axis_angle_to_matrix(const Vec3& axis_angle) {
  return axis_angle_to_quat(axis_angle).toRotationMatrix();
}

Vec3 matrix_to_axis_angle(const Mat3& rotation) {
  // Through the quaternion (Eigen uses Shepperd's method), which stays accurate near pi,
  // where the trace formula loses the axis.
  return quat_to_axis_angle(Quat(rotation));
}

bool is_valid_euler_order(const std::string& order) {
  if (order.size() != 3) return false;
  bool seen[3] = {false, false, false};
  for (char c : order) {
    if (c < 'X' || c > 'Z' || seen[axis_index(c)]) return false;
    seen[axis_index(c)] = true;
  }
  return true;
}

Mat3 euler_to_matrix(const Vec3& angles, const std::string& order) {
  if (!is_valid_euler_order(order))
    throw Error("invalid Euler order '" + order + "' (expected a permutation of XYZ)");
  return axis_rotation(order[0], angles[0]) * axis_rotation(order[1], angles[1]) *
         axis_rotation(order[2], angles[2]);
}

Vec3 matrix_to_euler(const Mat3& r, const std::string& order) {
  if (!is_valid_euler_order(order))
    throw Error("invalid Euler order '" + order + "' (expected a permutation of XYZ)");
  // R = R_i(a) R_j(b) R_k(c) with (i, j, k) the order. With sign s = +1 for an even
  // permutation of XYZ, r(i,k) = s * sin(b) and the other angles come from the row i and
  // column k of R (the standard Tait-Bryan extraction, written once for all six orders).
  const int i = axis_index(order[0]), j = axis_index(order[1]), k = axis_index(order[2]);
  const bool even = ((j - i + 3) % 3) == 1;
  const double s = even ? 1.0 : -1.0;
  const double sb = std::clamp(s * r(i, k), -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::abs(sb) < 1.0 - 1e-12) {
    a = std::atan2(-s * r(j, k), r(k, k));
    c = std::atan2(-s * r(i, j), r(i, i));
  } else {
    // Gimbal lock: only a +- c is determined; put it all into a.
    c = 0.0;
    a = std::atan2(s * r(k, j), r(j, j));
  }
  return Vec3(a, b, c);
}

Mat3 rotation_about_y(double angle) { return axis_rotation('Y', angle); }

double rotation_angle_between(const Mat3& a, const Mat3& b) {
  return matrix_to_axis_angle(a.transpose() * b).norm();
}

Mat3 minimal_rotation(const Vec3& from, const Vec3& to) {
  if (from.norm() < 1e-12 || to.norm() < 1e-12) return Mat3::Identity();
  return Quat::FromTwoVectors(from, to).toRotationMatrix();
}

Mat3 best_fit_rotation(const std::vector<Vec3>& from, const std::vector<Vec3>& to) {
  if (from.empty()) return Mat3::Identity();
  if (from.size() == 1) return minimal_rotation(from[0], to[0]);
  Mat3 h = Mat3::Zero();
  for (size_t n = 0; n < from.size(); ++n) {
    const double fn = from[n].norm(), tn = to[n].norm();
    if (fn < 1e-12 || tn < 1e-12) continue;
    h += (to[n] / tn) * (from[n] / fn).transpose();
  }
  Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

double wrap_angle(double angle) {
  double a = std::fmod(angle + kPi, 2.0 * kPi);
  if (a <= 0) a += 2.0 * kPi;
  return a - kPi;
}

void split_heading(const Mat3& rotation, double* heading, Mat3* tilt) {
  // Twist about Y from the quaternion: q_twist = normalize(w, 0, y, 0). It is undefined
  // only for a half turn about a horizontal axis (upside down), where heading 0 is used.
  Quat q(rotation);
  q.normalize();
  double h = 0.0;
  if (std::hypot(q.w(), q.y()) > 1e-9) h = wrap_angle(2.0 * std::atan2(q.y(), q.w()));
  *heading = h;
  *tilt = rotation_about_y(-h) * rotation;
}

}  // namespace dancelm
