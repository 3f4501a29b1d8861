#include <gtest/gtest.h>

#include <random>

#include "base/error.h"
#include "motion/rotation.h"

using namespace dancelm;

namespace {
constexpr double kPi = 3.14159265358979323846;
const char* kOrders[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};

Mat3 random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}
}  // namespace

TEST(Rotation, AxisAngleMatrixRoundTripOnRandomRotations) {
  std::mt19937 rng(1);
  for (int k = 0; k < 1000; ++k) {
    const Mat3 r = random_rotation(rng);
    const Vec3 v = matrix_to_axis_angle(r);
    EXPECT_LE(v.norm(), kPi + 1e-12);
    EXPECT_LT((axis_angle_to_matrix(v) - r).norm(), 1e-9);
    EXPECT_LT((quat_to_axis_angle(axis_angle_to_quat(v)) - v).norm(), 1e-9);
  }
}

TEST(Rotation, AngleZeroIsIdentityBothWays) {
  EXPECT_LT((axis_angle_to_matrix(Vec3::Zero()) - Mat3::Identity()).norm(), 1e-15);
  EXPECT_LT(matrix_to_axis_angle(Mat3::Identity()).norm(), 1e-15);
  const Vec3 tiny(1e-14, -2e-14, 3e-14);
  EXPECT_LT((matrix_to_axis_angle(axis_angle_to_matrix(tiny)) - tiny).norm(), 1e-20);
}

TEST(Rotation, AnglePiKeepsTheAxis) {
  for (const Vec3& axis :
       {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 2, -3).normalized()}) {
    const Mat3 r = axis_angle_to_matrix(axis * kPi);
    const Vec3 v = matrix_to_axis_angle(r);
    EXPECT_NEAR(v.norm(), kPi, 1e-9);
    EXPECT_NEAR(std::abs(v.normalized().dot(axis)), 1.0,
                1e-9);  // +axis or -axis: the same rotation
    EXPECT_LT((axis_angle_to_matrix(v) - r).norm(), 1e-9);
  }
}

TEST(Rotation, EulerRoundTripAllSixOrders) {
  std::mt19937 rng(2);
  for (const char* order : kOrders) {
    for (int k = 0; k < 300; ++k) {
      const Mat3 r = random_rotation(rng);
      const Vec3 e = matrix_to_euler(r, order);
      EXPECT_LT((euler_to_matrix(e, order) - r).norm(), 1e-9) << order;
    }
  }
}

TEST(Rotation, EulerMatchesTheProductOfAxisRotations) {
  const Vec3 a(0.3, -0.7, 1.1);
  const Mat3 expected = Eigen::AngleAxisd(a[0], Vec3::UnitZ()).toRotationMatrix() *
                        Eigen::AngleAxisd(a[1], Vec3::UnitX()).toRotationMatrix() *
                        Eigen::AngleAxisd(a[2], Vec3::UnitY()).toRotationMatrix();
  EXPECT_LT((euler_to_matrix(a, "ZXY") - expected).norm(), 1e-12);
}

TEST(Rotation, EulerAtGimbalLockStillReproducesTheMatrix) {
  for (const char* order : kOrders) {
    for (double middle : {kPi / 2, -kPi / 2}) {
      const Vec3 a(0.4, middle, -0.9);
      const Mat3 r = euler_to_matrix(a, order);
      const Vec3 e = matrix_to_euler(r, order);
      EXPECT_NEAR(e[2], 0.0, 1e-12) << order;  // documented choice at the singularity
      EXPECT_LT((euler_to_matrix(e, order) - r).norm(), 1e-6) << order;
    }
  }
}

TEST(Rotation, InvalidEulerOrderIsAnError) {
  EXPECT_THROW(euler_to_matrix(Vec3::Zero(), "XXY"), Error);
  EXPECT_THROW(matrix_to_euler(Mat3::Identity(), "AB"), Error);
}

TEST(Rotation, BestFitRecoversAKnownRotation) {
  std::mt19937 rng(3);
  const Mat3 r = random_rotation(rng);
  std::vector<Vec3> from = {Vec3(1, 0, 0), Vec3(0, 1, 0.2), Vec3(0.3, -0.4, 1)};
  std::vector<Vec3> to;
  for (const auto& f : from) to.push_back(r * f);
  EXPECT_LT((best_fit_rotation(from, to) - r).norm(), 1e-9);
  const Mat3 m = minimal_rotation(Vec3(0, -1, 0), Vec3(0.1, -1, 0.05));
  EXPECT_LT((m * Vec3(0, -1, 0)).normalized().cross(Vec3(0.1, -1, 0.05).normalized()).norm(),
            1e-12);
}

TEST(Rotation, SplitHeadingSeparatesYawFromTilt) {
  const Mat3 tilt = axis_angle_to_matrix(Vec3(0.2, 0.0, -0.1));
  for (double heading : {0.0, 1.0, -2.5, 3.1}) {
    double h;
    Mat3 t;
    split_heading(rotation_about_y(heading) * tilt, &h, &t);
    EXPECT_NEAR(wrap_angle(h - heading), 0.0, 1e-9);
    EXPECT_LT((t - tilt).norm(), 1e-9);
    EXPECT_NEAR(matrix_to_axis_angle(t).y(), 0.0, 1e-9);  // the tilt's axis is horizontal
  }
  EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-kPi), kPi, 1e-12);
}
