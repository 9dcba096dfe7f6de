#include "skilltransfer/kinematics/psm.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

using namespace skilltransfer::kinematics;

namespace {

Eigen::Matrix4d rcm_pose() {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  T.topRightCorner<3, 1>() << -0.10, -0.08, 0.22;
  return T;
}

Vector6d random_q(std::mt19937& rng, const PsmLimits& L, double wrist_scale = 1.0) {
  std::uniform_real_distribution<double> u(0.05, 0.95);
  Vector6d q;
  for (int j = 0; j < 6; ++j) q[j] = L.q_min[j] + (L.q_max[j] - L.q_min[j]) * u(rng);
  q.tail<2>() *= wrist_scale;
  q[2] = std::max(q[2], 0.03);
  return q;
}

Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace

TEST(Psm, MatchesTrocarClosedFormAtZeroWrist) {
  std::mt19937 rng(7);
  const PsmArm arm(rcm_pose());
  for (int i = 0; i < 500; ++i) {
    Vector6d q = random_q(rng, arm.limits());
    q.tail<2>().setZero();
    const Eigen::Matrix4d T = arm.forward(q);
    const TrocarJoints tq{q[0], q[1], q[2] + PsmArm::kDepthOffset, q[3]};
    EXPECT_LT((T.topRightCorner<3, 1>() - arm.trocar().forward_position(tq)).norm(), 1e-12);
    // The jaws (tip z axis) point along the shaft into the body.
    EXPECT_LT((T.block<3, 1>(0, 2) - arm.trocar().shaft_direction(q[0], q[1])).norm(), 1e-12);
    const auto [p, d] = arm.shaft_line(q);
    EXPECT_LT((d - arm.trocar().shaft_direction(q[0], q[1])).norm(), 1e-12);
  }
}

TEST(Psm, HomeTipDepthFromPublishedTable) {
  // q = 0 except insertion: tip straight down the RCM z axis at q3 - 0.4318 + 0.4162 + 0.0091
  // + 0.0102 = q3 + 0.0037 m.
  const PsmArm arm;
  Vector6d q = Vector6d::Zero();
  q[2] = 0.1;
  const Eigen::Matrix4d T = arm.forward(q);
  EXPECT_NEAR(T(0, 3), 0.0, 1e-15);
  EXPECT_NEAR(T(1, 3), 0.0, 1e-15);
  EXPECT_NEAR(T(2, 3), -(0.1 + 0.0037), 1e-12);
}

TEST(Psm, ShaftAlwaysThroughRcm) {
  std::mt19937 rng(5);
  const PsmArm arm(rcm_pose());
  for (int i = 0; i < 500; ++i) EXPECT_LT(arm.rcm_error(random_q(rng, arm.limits())), 1e-12);
}

TEST(Psm, JacobianMatchesFiniteDifferences) {
  std::mt19937 rng(9);
  const PsmArm arm(rcm_pose());
  const double h = 1e-6;
  for (int i = 0; i < 100; ++i) {
    const Vector6d q = random_q(rng, arm.limits());
    const Matrix6d J = arm.jacobian(q);
    const Eigen::Matrix3d R0 = arm.forward(q).topLeftCorner<3, 3>();
    for (int j = 0; j < 6; ++j) {
      Vector6d qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      const Eigen::Matrix4d Tp = arm.forward(qp), Tm = arm.forward(qm);
      const Eigen::Vector3d dv = (Tp.topRightCorner<3, 1>() - Tm.topRightCorner<3, 1>()) / (2 * h);
      const Eigen::Vector3d dw = (log_so3(Tp.topLeftCorner<3, 3>() * R0.transpose()) -
                                  log_so3(Tm.topLeftCorner<3, 3>() * R0.transpose())) /
                                 (2 * h);
      EXPECT_LT((J.block<3, 1>(0, j) - dv).norm(), 1e-7) << "column " << j;
      EXPECT_LT((J.block<3, 1>(3, j) - dw).norm(), 1e-7) << "column " << j;
    }
  }
}

TEST(Psm, InversePositionReachesTipWithWrist) {
  std::mt19937 rng(13);
  const PsmArm arm(rcm_pose());
  for (int i = 0; i < 300; ++i) {
    const Vector6d q = random_q(rng, arm.limits(), 0.5);
    const Eigen::Vector3d tip = arm.forward(q).topRightCorner<3, 1>();
    const Vector6d r = arm.inverse_position(tip, q.tail<3>());
    EXPECT_LT((arm.forward(r).topRightCorner<3, 1>() - tip).norm(), 1e-10);
    EXPECT_LT((r.head<3>() - q.head<3>()).norm(), 1e-7);
    EXPECT_LT(arm.rcm_error(r), 1e-12);
  }
}

TEST(Psm, InversePoseRoundTrip) {
  std::mt19937 rng(17);
  const PsmArm arm(rcm_pose());
  int solved = 0;
  for (int i = 0; i < 100; ++i) {
    const Vector6d q = random_q(rng, arm.limits(), 0.6);
    const Eigen::Matrix4d T = arm.forward(q);
    const Vector6d r = arm.inverse_pose(T);
    const Eigen::Matrix4d Tr = arm.forward(r);
    EXPECT_LT((Tr.topRightCorner<3, 1>() - T.topRightCorner<3, 1>()).norm(), 1e-9);
    EXPECT_LT(log_so3(Tr.topLeftCorner<3, 3>() * T.topLeftCorner<3, 3>().transpose()).norm(),
              1e-9);
    ++solved;
  }
  EXPECT_EQ(solved, 100);
}

TEST(Psm, OutOfRangeTargetThrows) {
  const PsmArm arm;
  EXPECT_THROW(arm.inverse_position(Eigen::Vector3d(0, 0, -0.5)), TrocarLimitError);
  EXPECT_THROW(arm.inverse_position(Eigen::Vector3d(0, 0, 0.1)), TrocarLimitError);
}
