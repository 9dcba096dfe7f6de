#include "skilltransfer/kinematics/trocar.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

using namespace skilltransfer::kinematics;

namespace {

Eigen::Matrix3d tilted() {
  return (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

TrocarJoints random_joints(std::mt19937& rng, const TrocarLimits& L) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), ud(0.0, 1.0);
  TrocarJoints q;
  q.yaw = 0.95 * L.yaw_max * u(rng);
  q.pitch = 0.95 * L.pitch_max * u(rng);
  q.depth = L.depth_min + (L.depth_max - L.depth_min) * (0.02 + 0.96 * ud(rng));
  q.roll = M_PI * u(rng);
  return q;
}

Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace

TEST(Trocar, StraightDownAtZeroJoints) {
  const Trocar t(Eigen::Vector3d(0.1, -0.08, 0.22));
  TrocarJoints q;
  q.depth = 0.1;
  EXPECT_LT((t.forward_position(q) - Eigen::Vector3d(0.1, -0.08, 0.12)).norm(), 1e-15);
  const Eigen::Matrix4d T = t.forward(q);
  EXPECT_LT((T.block<3, 1>(0, 2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-15);
}

TEST(Trocar, ForwardInverseRoundTrip) {
  std::mt19937 rng(7);
  const Trocar t(Eigen::Vector3d(-0.1, -0.08, 0.22), tilted());
  for (int i = 0; i < 2000; ++i) {
    const TrocarJoints q = random_joints(rng, t.limits());
    const Eigen::Vector3d tip = t.forward_position(q);
    const TrocarJoints r = t.inverse(tip, q.roll);
    EXPECT_NEAR(r.yaw, q.yaw, 1e-9);
    EXPECT_NEAR(r.pitch, q.pitch, 1e-9);
    EXPECT_NEAR(r.depth, q.depth, 1e-12);
    EXPECT_DOUBLE_EQ(r.roll, q.roll);
    // The instrument frame's origin is the tip and its z axis passes through the fulcrum.
    const Eigen::Matrix4d T = t.forward(r);
    EXPECT_LT((T.topRightCorner<3, 1>() - tip).norm(), 1e-12);
    EXPECT_LT(Trocar::line_distance(t.fulcrum(), tip, T.block<3, 1>(0, 2)), 1e-12);
    EXPECT_NEAR((t.fulcrum() + r.depth * T.block<3, 1>(0, 2) - tip).norm(), 0.0, 1e-12);
  }
}

TEST(Trocar, JacobianMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  const Trocar t(Eigen::Vector3d(0.0, 0.12, 0.22), tilted());
  const double h = 1e-6;
  for (int i = 0; i < 200; ++i) {
    const TrocarJoints q = random_joints(rng, t.limits());
    const auto J = t.jacobian(q);
    const Eigen::Matrix4d T0 = t.forward(q);
    for (int j = 0; j < 4; ++j) {
      Eigen::Vector4d v = q.vector();
      v[j] += h;
      const TrocarJoints qp{v[0], v[1], v[2], v[3]};
      v[j] -= 2 * h;
      const TrocarJoints qm{v[0], v[1], v[2], v[3]};
      const Eigen::Matrix4d Tp = t.forward(qp), Tm = t.forward(qm);
      const Eigen::Vector3d dv = (Tp.topRightCorner<3, 1>() - Tm.topRightCorner<3, 1>()) / (2 * h);
      const Eigen::Vector3d dw =
          (log_so3(Tp.topLeftCorner<3, 3>() * T0.topLeftCorner<3, 3>().transpose()) -
           log_so3(Tm.topLeftCorner<3, 3>() * T0.topLeftCorner<3, 3>().transpose())) /
          (2 * h);
      EXPECT_LT((J.block<3, 1>(0, j) - dv).norm(), 1e-7) << "linear column " << j;
      EXPECT_LT((J.block<3, 1>(3, j) - dw).norm(), 1e-7) << "angular column " << j;
    }
  }
}

TEST(Trocar, LimitsRaiseTypedErrors) {
  const Trocar t(Eigen::Vector3d(0, 0, 0.22));
  TrocarJoints q;
  // Too shallow, too deep, behind the fulcrum (yaw), too steep sideways (pitch).
  EXPECT_EQ(t.inverse_status({0, 0, 0.219}, 0.0, q), TrocarStatus::depth_below_min);
  EXPECT_EQ(t.inverse_status({0, 0, -0.2}, 0.0, q), TrocarStatus::depth_above_max);
  EXPECT_EQ(t.inverse_status({0, 0, 0.3}, 0.0, q), TrocarStatus::yaw_limit);
  EXPECT_EQ(t.inverse_status({0, 0.1, 0.21}, 0.0, q), TrocarStatus::pitch_limit);
  EXPECT_EQ(t.inverse_status({NAN, 0, 0}, 0.0, q), TrocarStatus::non_finite);
  EXPECT_EQ(t.inverse_status({0.05, 0.02, 0.1}, 0.0, q), TrocarStatus::ok);
  EXPECT_THROW(t.inverse({0, 0, -0.2}), TrocarLimitError);
  EXPECT_THROW(t.inverse({0, 0, 0.3}), skilltransfer::InvalidInput);
  try {
    t.inverse({0, 0, -0.2});
  } catch (const TrocarLimitError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("depth_max"), std::string::npos) << m;
    EXPECT_NE(m.find("0.42"), std::string::npos) << m;  // the value
  }
  EXPECT_THROW(Trocar(Eigen::Vector3d::Zero(), 2.0 * Eigen::Matrix3d::Identity()),
               skilltransfer::InvalidInput);
  EXPECT_THROW(Trocar(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(),
                      TrocarLimits{0.1, 0.05, 1.0, 1.0}),
               skilltransfer::InvalidInput);
}

TEST(Trocar, BatchMatchesSingle) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  const Trocar t(Eigen::Vector3d(0.1, -0.08, 0.22));
  const int n = 500;
  RowMatrixX3d tips(n, 3);
  Eigen::VectorXd roll(n);
  for (int i = 0; i < n; ++i) {
    tips.row(i) << u(rng), u(rng), 0.12 + u(rng);
    roll[i] = 10 * u(rng);
  }
  tips.row(7) << 0.1, -0.08, 0.5;  // behind the fulcrum
  RowMatrixX4d J(n, 4);
  RowMatrixX3d D(n, 3), P(n, 3), D2(n, 3);
  StatusVector S(n);
  t.inverse_batch(tips, roll, J, D, S);
  for (int i = 0; i < n; ++i) {
    TrocarJoints q;
    const auto s = t.inverse_status(tips.row(i).transpose(), roll[i], q);
    EXPECT_EQ(static_cast<int>(S[i]), static_cast<int>(s));
    EXPECT_EQ(J(i, 0), q.yaw);
    EXPECT_EQ(J(i, 2), q.depth);
    EXPECT_EQ(J(i, 3), roll[i]);
  }
  EXPECT_EQ(S[7], static_cast<std::int8_t>(TrocarStatus::yaw_limit));
  t.forward_batch(J, P, D2);
  EXPECT_LT((P - tips).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((D2 - D).cwiseAbs().maxCoeff(), 1e-12);
  RowMatrixX4d Jbad(n - 1, 4);
  EXPECT_THROW(t.inverse_batch(tips, roll, Jbad, D, S), skilltransfer::InvalidInput);
}
